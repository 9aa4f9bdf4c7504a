"""The whole loop: glove replay over UDP -> hand, camera replay of a moving real hand -> MediaPipe
-> PnP -> filter -> workspace map -> IK -> arm, on the simulated arm and hand."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from assets import asset_path
from drivers.camera.synthetic_video import circle_path, write_video
from drivers.errors import DriverError
from mapping.arm_ik import ArmIK
from mapping.arm_kinematics import base_T_palm
from mapping.camera_intrinsics import estimate_intrinsics
from mapping.workspace import WorkspaceMap
from server.teleop.latency import CAMERA_STAGES
from server.teleop.loop import TeleopLoop
from server.teleop.tracking_process import TrackingProcess
from server.teleop.wrist_channel import WristChannelParts
from tests.teleop.conftest import HOME_ARM

cv2 = pytest.importorskip("cv2")
pytest.importorskip("mediapipe", reason="wrist tracking needs mediapipe (scripts/install)")
from mapping.hand_landmarks import HandLandmarkerConfig  # noqa: E402
from mapping.wrist_tracker import WristTrackerConfig  # noqa: E402

PHOTO = asset_path("camera", "hand_photo.jpg")


@pytest.fixture(scope="module")
def hand_video(tmp_path_factory) -> Path:
    photo = cv2.imread(str(PHOTO))
    path = tmp_path_factory.mktemp("video") / "hand.avi"
    return write_video(path, photo, circle_path(90, radius_px=40.0, angle_deg=8.0), fps=30.0)


def _parts() -> WristChannelParts:
    return WristChannelParts(WorkspaceMap(), ArmIK(), base_T_palm)


@pytest.mark.parametrize("channel_in_child", [True, False], ids=["ik-in-tracking", "ik-in-loop"])
def test_glove_and_camera_drive_the_simulated_robot(glove_stream, sim_hand, sim_arm, lookup,
                                                    hand_video, channel_in_child):  # fmt: skip
    camera = {"type": "replay", "path": str(hand_video), "loop": True}
    config = WristTrackerConfig(landmarks=HandLandmarkerConfig(model="lite"))  # the console's
    tracking = TrackingProcess(camera, estimate_intrinsics(640, 480, 60.0), config,
                               channel=_parts() if channel_in_child else None)  # fmt: skip
    wrist = tracking.channel if channel_in_child else _parts().build()
    assert wrist is not None
    glove_stream.sender.loop = True
    with tracking:
        loop = TeleopLoop(arm=sim_arm, hand=sim_hand, glove=glove_stream.receiver, lookup=lookup,
                          wrist_source=tracking, wrist=wrist)  # fmt: skip
        loop.controls.press_deadman()
        wrist.engage_clutch()
        glove_stream.start()
        loop.start()
        try:
            deadline = time.monotonic() + 20.0
            while time.monotonic() < deadline and (
                len(loop.latency.samples("camera_to_arm")) < 40 or loop.status().hand_commands < 40
            ):
                time.sleep(0.1)
        finally:
            loop.stop()
    status = loop.status()
    assert status.fault is None and status.clutch_engaged, (wrist.outcomes, tracking.rejections)
    assert status.hand_commands >= 40, status
    assert len(loop.latency.samples("camera_to_arm")) >= 40, (
        status,
        wrist.outcomes,
        tracking.rejections,
    )
    # The arm followed the hand on the video: it left the home pose, inside its limits.
    q = np.array(sim_arm.read_state().positions)
    assert np.linalg.norm(q - HOME_ARM) > 0.01
    palm_travel = np.linalg.norm(base_T_palm(q)[:3, 3] - base_T_palm(HOME_ARM)[:3, 3])
    assert 0.002 < palm_travel < 0.5
    # Every command was built from inputs younger than the watchdog age.
    for c in loop.commands:
        stamps = [s for s in (c.glove_stamp, c.camera_stamp) if s is not None]
        assert all(0.0 <= c.decided_at - s <= 0.1 for s in stamps), c
    stages = loop.latency.summary()
    for stage in CAMERA_STAGES:  # every stage the console's latency table names was recorded
        assert stages[stage].count > 0, stage
    assert stages["camera_to_arm"].p50_ms < 100.0


def test_tracking_process_reports_a_camera_that_cannot_open(tmp_path):
    missing = {"type": "replay", "path": str(tmp_path / "none.avi")}
    with pytest.raises(DriverError, match="failed to start"):
        TrackingProcess(missing, estimate_intrinsics(640, 480, 60.0)).start()


def test_the_tracking_process_channel_gives_the_loop_process_channel_s_targets(hand_video):
    """The same recorded observations, the same measured joints: the wrist channel in the
    tracking process gives the arm targets a channel in the loop's process gives."""
    camera = {"type": "replay", "path": str(hand_video), "loop": True}
    config = WristTrackerConfig(landmarks=HandLandmarkerConfig(model="lite"))
    tracking = TrackingProcess(camera, estimate_intrinsics(640, 480, 60.0), config,
                               channel=_parts())  # fmt: skip
    followed = []
    with tracking:
        child = tracking.channel
        assert child is not None and not child.clutch_engaged
        child.engage_clutch()
        deadline = time.monotonic() + 30.0
        while len([a for _, a, _ in followed if a.q is not None]) < 25:
            assert time.monotonic() < deadline, (child.outcomes, tracking.rejections)
            observation = tracking.next_observation(1.0)
            if observation is not None:
                sequence = tracking.followed(observation).sequence
                followed.append((observation, child.follow(observation, HOME_ARM), sequence))
        assert child.clutch_engaged
        child.release_clutch()
        assert not child.clutch_engaged
    first = next(i for i, (_, arm, _) in enumerate(followed) if arm.q is not None)
    # The child follows every observation; the parent may skip one that a newer one superseded
    # (each IK solve is seeded by the one before): compare the unbroken run from the engaging one.
    run = [followed[first]]
    for entry in followed[first + 1 :]:
        if entry[2] != run[-1][2] + 1:
            break
        run.append(entry)
    assert len(run) >= 10, [s for *_, s in followed]
    local = _parts().build()
    local.engage_clutch()
    moved = 0.0
    for observation, arm, _ in run:
        expected = local.follow(observation, HOME_ARM)
        assert arm.q is not None and expected.q is not None
        assert np.allclose(arm.q, expected.q, atol=1e-9), (arm, expected)
        assert arm.stamp == observation.stamp and set(arm.timings) >= {"workspace", "ik"}
        moved = max(moved, float(np.max(np.abs(np.subtract(arm.q, HOME_ARM)))))
    assert moved > 1e-3  # the hand on the video moved the target: not a trivially equal pose
