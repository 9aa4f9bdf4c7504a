"""The Episodes panel in a real browser: a teleoperated session is listed, replayed in the scene
(play to the end: the scene's robot reaches the recorded final pose) and stopped; no device
moves while it replays."""

from __future__ import annotations

import time

import pytest

from server.console.replay import ReplayError
from server.demos import episode_data
from tests.browser.conftest import RunningConsole
from tests.browser.test_console_browser import _open_console
from tests.server.conftest import take_control


def _record_a_session(running_console: RunningConsole) -> int:
    http = running_console.http
    holder = take_control(http, "episode-test")
    try:
        assert http.post("/api/teleop/start", headers=holder).is_success
        assert http.post("/api/teleop/deadman", json={"held": True}, headers=holder).is_success
        deadline = time.monotonic() + 20.0
        while http.get("/api/teleop").json()["hand_commands"] < 20:
            assert time.monotonic() < deadline, "the session sent no hand commands"
            assert http.post("/api/control/renew", json={}, headers=holder).is_success
            time.sleep(0.05)
    finally:
        http.post("/api/teleop/stop", headers=holder)
        http.delete("/api/control", headers=holder)
    newest = http.get("/api/demos").json()["episodes"][0]
    assert newest["samples"] > 20 and not newest["recording"]
    return int(newest["id"])


def test_an_episode_is_listed_replayed_and_stopped(running_console: RunningConsole, browser):
    console = running_console.console
    episode = _record_a_session(running_console)
    arm_before = console.arm.read_state().positions
    hand_commands = console.hand.commands_accepted
    page = _open_console(browser, running_console.url)
    try:
        page.get_by_text("Episodes", exact=True).click()  # the folder opens
        page.get_by_role("button", name="Refresh episodes").click()
        # listed, and chosen: the newest is
        page.get_by_text(f"newest #{episode}:").wait_for(timeout=10_000)
        page.get_by_role("button", name="Replay", exact=True).click()
        page.get_by_text(f"Replaying episode {episode}:").wait_for(timeout=10_000)
        assert console.replay.active and console.replay.episode == episode

        page.get_by_text("Play", exact=True).click()
        record = console.demos.episodes.get_episode(episode)
        timeline = episode_data.resample(episode_data.load(console.demos.episode_dir(record)), 30)
        end = f"{timeline.t[-1]:.2f} / {timeline.t[-1]:.2f} s"
        page.get_by_text(end).wait_for(timeout=60_000)  # played to the end
        final = timeline.state[-1]
        shown_arm, shown_hand = console.scene.robot._last
        assert shown_arm == tuple(float(v) for v in final[:7])
        assert shown_hand == tuple(int(round(p)) for p in final[7:])
        # Replay drew the recording; the devices were not touched.
        assert console.arm.read_state().positions == arm_before
        assert console.hand.commands_accepted == hand_commands

        page.get_by_role("button", name="Stop replay").click()
        page.get_by_text("Not replaying.").wait_for(timeout=10_000)
        assert not console.replay.active
    finally:
        page.close()
        console.replay.stop()


def test_replay_is_refused_while_teleoperation_runs(running_console: RunningConsole) -> None:
    console, http = running_console.console, running_console.http
    episode = _record_a_session(running_console)
    holder = take_control(http, "episode-test")
    try:
        assert http.post("/api/teleop/start", headers=holder).is_success
        with pytest.raises(ReplayError, match="stop teleoperation first"):
            console.replay.replay(episode)
        assert not console.replay.active
    finally:
        http.post("/api/teleop/stop", headers=holder)
        http.delete("/api/control", headers=holder)
