"""Replay in the console on a real viser server: seeking shows the recorded pose and the camera
frame of that time, playing reaches the last recorded pose, and what cannot be replayed is
refused with the reason."""

from __future__ import annotations

import numpy as np
import pytest
import viser

from operator_ui import GhostLayer, default_hand_geometry
from server.console.replay import ConsoleReplay, ReplayError
from server.demos.service import DemoService
from server.storage import Store
from tests.server.test_demo_export import _record
from tests.teleop.waiting import wait_until


@pytest.fixture
def store(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path / "data")
    yield store
    store.close()


@pytest.fixture
def server():
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    yield server
    server.stop()


def test_seek_play_and_stop_show_the_recording(store, server) -> None:
    demos = DemoService(store)
    episode = _record(store, "replayed", 1.0, with_frames=True)  # q = t, grey 5 per 0.1 s
    shown: list[tuple[list[float], list[int]]] = []
    notes: list[str] = []
    running = [False]
    ghost = GhostLayer(server, default_hand_geometry(), lambda _: None, root="/replay/ghost")
    replay = ConsoleReplay(server, demos, lambda arm, hand: shown.append((arm, hand)), ghost,
                           lambda _: None, lambda: running[0], notes.append)  # fmt: skip
    try:
        replay.refresh()
        assert replay.panel.episode_dropdown.value.startswith(f"#{episode} ")
        replay.replay(episode)
        assert replay.active and shown[-1][0] == pytest.approx([0.0] * 7)

        replay.seek(0.55)  # tick 16 of 30 Hz (0.533 s): measured q of cycle 52 = 0.52 rad
        assert replay.time == pytest.approx(0.55)
        assert shown[-1][0] == pytest.approx([0.52] * 7)
        assert shown[-1][1] == [490] * 7  # the robot view's hand reading at 0.50 s (cycle 49)
        image = np.asarray(replay.panel.camera_image.image)
        assert image.shape == (24, 32, 3) and abs(int(np.median(image)) - 25) <= 3  # frame 5

        replay.set_speed(4.0)
        replay.play(True)
        assert wait_until(lambda: replay.time >= 1.0 and not replay._playing.is_set(), 20.0)
        assert shown[-1][0] == pytest.approx([0.99] * 7)  # the last measured pose
        replay.stop()
        assert not replay.active and replay.panel.status_markdown.content == "Not replaying."

        running[0] = True
        with pytest.raises(ReplayError, match="stop teleoperation first"):
            replay.replay(episode)
        running[0] = False
        recording = demos.episodes.open_episode("episodes/open", "console-2", None)
        with pytest.raises(ReplayError, match="still being recorded"):
            replay.replay(recording.id)
        with pytest.raises(ReplayError, match="press Replay first"):
            replay.play(True)
        with pytest.raises(ReplayError, match="speed"):
            replay.set_speed(0.0)
    finally:
        replay.close()
