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
from server.teleop.loop import TeleopLoop
from server.teleop.wrist_channel import WristChannel
from server.teleop.wrist_source import TrackingProcess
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


def test_glove_and_camera_drive_the_simulated_robot(glove_stream, sim_hand, sim_arm, lookup,
                                                    hand_video):  # fmt: skip
    camera = {"type": "replay", "path": str(hand_video), "loop": True}
    config = WristTrackerConfig(landmarks=HandLandmarkerConfig(model="lite"))  # the console's
    tracking = TrackingProcess(camera, estimate_intrinsics(640, 480, 60.0), config)
    wrist = WristChannel(WorkspaceMap(), ArmIK(), base_T_palm)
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
    stages_run = (
        "grab",
        "camera_pickup",
        "colour",
        "landmarks",
        "pnp",
        "filter",
        "workspace",
        "ik",
        "arm_write",
    )
    for stage in (*stages_run, "camera_to_arm"):
        assert stages[stage].count > 0, stage
    assert stages["camera_to_arm"].p50_ms < 100.0


def test_tracking_process_reports_a_camera_that_cannot_open(tmp_path):
    missing = {"type": "replay", "path": str(tmp_path / "none.avi")}
    with pytest.raises(DriverError, match="failed to start"):
        TrackingProcess(missing, estimate_intrinsics(640, 480, 60.0)).start()
