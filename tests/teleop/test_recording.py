"""Recording demonstrations from a real loop: glove replay over UDP -> simulated hand, a replayed
camera with a scripted wrist -> IK -> simulated arm; episodes in a real SQLite store."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from drivers.camera.replay_camera import ReplayCamera, ReplayCameraConfig
from mapping.arm_ik import ArmIK
from mapping.arm_kinematics import base_T_palm
from mapping.workspace import WorkspaceMap
from server.demos import episode_data, episode_file
from server.demos.recorder import EpisodeRecorder, RecorderConfig
from server.demos.service import DemoService
from server.storage import Store
from server.teleop.frames import FrameSampling, decode_frame
from server.teleop.loop import TeleopLoop
from server.teleop.records import CycleSample
from server.teleop.tracking_process import TrackingProcess
from server.teleop.wrist_channel import WristChannel
from server.teleop.wrist_source import InProcessWristSource
from tests.teleop.test_arm_channel import ScriptedTracker, blank_video  # noqa: F401
from tests.teleop.waiting import wait_until


@pytest.fixture
def store(tmp_path):
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path)
    yield store
    store.close()


def _episode_lines(demos: DemoService, record) -> list[dict]:
    return list(episode_file.read_lines(demos.episode_dir(record) / episode_file.SAMPLES).records)


def test_an_episode_records_what_the_loop_commanded(
    store,
    glove_stream,
    sim_hand,
    sim_arm,
    lookup,
    blank_video,  # noqa: F811
) -> None:
    camera = ReplayCamera(ReplayCameraConfig(path=str(blank_video), loop=True))
    wrist = WristChannel(WorkspaceMap(), ArmIK(), base_T_palm)
    demos = DemoService(store, config=RecorderConfig(queue_size=100_000))
    glove_stream.sender.loop = True
    with camera:
        source = InProcessWristSource(camera, ScriptedTracker(), FrameSampling(every=2, width=32))
        loop = TeleopLoop(arm=sim_arm, hand=sim_hand, glove=glove_stream.receiver,
                          lookup=lookup, wrist_source=source, wrist=wrist)  # fmt: skip
        loop.controls.press_deadman()
        wrist.engage_clutch()
        glove_stream.start()
        demos.started(loop, "console-7")  # as TeleopService does: before the first cycle
        loop.start()
        try:
            assert wait_until(
                lambda: loop.status().hand_commands >= 30 and loop.status().arm_commands >= 15,
                timeout=30.0,
            ), loop.status()
        finally:
            loop.stop()
            demos.stopped()
    (record,) = demos.episodes.list_episodes()
    assert record.complete and record.operator == "console-7" and record.outcome is None
    assert record.counts["cycles"]["dropped"] == 0
    lines = [r for r in _episode_lines(demos, record) if r["kind"] == "cycle"]
    assert record.samples == len(lines) == record.counts["cycles"]["written"]
    # Every command the loop wrote is in the episode, in order, with the same values.
    arm_written = [list(c.arm) for c in loop.commands if c.arm is not None]
    hand_written = [list(c.hand) for c in loop.commands if c.hand is not None]
    arm_recorded = [r["arm_command"] for r in lines if r["arm_command"] is not None]
    hand_recorded = [r["hand_command"] for r in lines if r["hand_command"] is not None]
    assert hand_recorded == hand_written and len(hand_written) >= 30
    # Every setpoint the arm got was recorded, in order; those recorded but not sent were
    # dropped by the arm writer (counted) or still queued when the loop stopped (one at most).
    assert len(arm_written) >= 15
    remaining = iter(arm_recorded)
    assert all(any(q == r for r in remaining) for q in arm_written)
    stats = loop.arm_writer.stats
    not_sent = stats.superseded + stats.expired + stats.starved + stats.refused
    assert 0 <= len(arm_recorded) - len(arm_written) - not_sent <= 1
    # Measured joints, glove angles, the wrist pose and the latency stamps are there too.
    assert all(len(r["arm_measured"]) == 7 for r in lines)
    assert sum(r["glove"] is not None for r in lines) >= 30
    assert any(r["wrist"] is not None and len(r["wrist"]) == 16 for r in lines)
    wrote = [r["latency"] for r in lines if r["trigger"] == "glove" and r["hand_command"]]
    assert wrote and all(0 < s["hand_write"] <= s["glove_to_hand"] for s in wrote)
    assert all({"glove_pickup", "lookup", "safety"} <= set(s) for s in wrote)
    times = [r["t"] for r in lines]
    assert times == sorted(times)
    assert record.duration_s == pytest.approx(times[-1] - times[0])
    # Camera frames: whole JPEGs, listed with their capture stamps.
    data = episode_data.load(demos.episode_dir(record))
    assert record.frames == len(data.frame_files) > 0
    assert all(f.read_bytes()[:2] == b"\xff\xd8" for f in data.frame_files)


def test_a_full_queue_drops_and_counts_instead_of_blocking(tmp_path) -> None:
    config = RecorderConfig(queue_size=2, late_after_s=1.0)
    # the writer's clock reads 2.5 s: the sample taken at 1.0 s is late, the one at 2.0 s not
    recorder = EpisodeRecorder(tmp_path / "ep", {"episode_id": 1}, config, clock=lambda: 2.5)
    sample = CycleSample(1.0, "watchdog", None, None, None, None, (0.0,) * 7, None,
                         "deadman", {}, None, None)  # fmt: skip
    for i in range(5):  # the writer is not running yet: the queue fills after two
        recorder.offer_cycle(replace(sample, at=1.0 + i))
    recorder.offer_frame(1.0, 0, b"\xff\xd8")
    recorder.start()
    summary = recorder.close()
    assert summary.counts["cycles"] == {"written": 2, "dropped": 3, "late": 1}
    assert summary.counts["frames"]["dropped"] == 1 and summary.samples == 2
    data = episode_data.load(tmp_path / "ep")
    assert data.samples == 2 and list(data.t) == [0.0, 1.0] and data.hold == ("deadman",) * 2


def test_a_crash_truncated_episode_loads_to_its_last_complete_sample(store) -> None:
    demos = DemoService(store)
    record = demos.episodes.open_episode("episodes/crashed", "console-3", None)
    directory = store.data_dir / record.directory
    episode_file.write_header(directory, {"episode_id": record.id})
    lines = [
        episode_file.encode_line(
            {
                "kind": "cycle",
                "t": 10.0 + i / 100,
                "arm_command": [0.1 * i] * 7,
                "arm_measured": [0.0] * 7,
                "hand_command": [i] * 7,
                "hand_measured": None,
            }
        )  # fmt: skip
        for i in range(5)
    ]
    whole = b"".join(lines)
    (directory / episode_file.SAMPLES).write_bytes(whole + lines[0][:17])  # a torn last record
    assert demos.recover() == [record.id]
    recovered = demos.episodes.get_episode(record.id)
    assert not recovered.complete and recovered.samples == 5 and recovered.ended_at is not None
    assert recovered.duration_s == pytest.approx(0.04)
    data = episode_data.load(directory)
    assert data.samples == 5 and data.dropped_bytes == 17
    assert data.arm_command[-1] == pytest.approx([0.4] * 7)
    assert demos.recover() == []  # closed once
    assert json.loads(lines[4])["hand_command"] == [4] * 7
    assert np.all(np.isfinite(data.arm_measured))


def test_the_tracking_process_sends_downsampled_frames(blank_video) -> None:  # noqa: F811
    pytest.importorskip("mediapipe", reason="wrist tracking needs mediapipe (scripts/install)")
    from mapping.camera_intrinsics import estimate_intrinsics
    from mapping.hand_landmarks import HandLandmarkerConfig
    from mapping.wrist_tracker import WristTrackerConfig

    camera = {"type": "replay", "path": str(blank_video), "loop": True}
    config = WristTrackerConfig(landmarks=HandLandmarkerConfig(model="lite"))
    tracking = TrackingProcess(camera, estimate_intrinsics(64, 48, 60.0), config,
                               frames=FrameSampling(every=2, width=32))  # fmt: skip
    frames: list[tuple[float, int, bytes]] = []
    tracking.on_frame = lambda *frame: frames.append(frame)
    with tracking:
        # The blank video has no hand: no observation, but its frames still come.
        assert wait_until(lambda: tracking.next_observation(0.05) or len(frames) >= 6, 30.0)
    assert len(frames) >= 6
    indices = [index for _, index, _ in frames]
    # every 2nd frame the source saw (it skips frames when it falls behind the camera)
    assert all(b - a >= 2 for a, b in zip(indices, indices[1:], strict=False))
    assert decode_frame(frames[0][2]).shape == (24, 32, 3)
    stamps = [stamp for stamp, _, _ in frames]
    assert stamps == sorted(stamps)
