"""The wrist channel's set-up: camera intrinsics, workspace map, tracking process and IK."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from drivers import parse_driver_spec
from server.core.settings import Settings
from server.teleop.errors import TeleopError
from server.teleop.frames import FrameSampling
from server.teleop.tracking_process import ChildWristChannel, TrackingProcess
from server.teleop.wrist_channel import WristChannelParts


def camera_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError as e:
        raise TeleopError(f"camera_size must look like 640x480, got {text!r}") from e
    return width, height


def wrist_parts(
    settings: Settings, tool0_T_palm: NDArray[np.float64] | None
) -> tuple[TrackingProcess, ChildWristChannel]:
    """The tracking process and the wrist channel for `settings.camera_driver`; the IK solves for
    the palm of a hand mounted at `tool0_T_palm` (4x4; None: sim.arm_urdf.tool0_T_palm)."""
    from mapping import camera_intrinsics
    from mapping.arm_ik import ArmIK
    from mapping.arm_kinematics import SDA5F_PALM_KINEMATICS, ArmKinematics
    from mapping.hand_landmarks import HandLandmarkerConfig
    from mapping.workspace import (
        DEFAULT_CALIBRATION,
        WorkspaceMap,
        WorkspaceMapConfig,
        load_calibration,
    )
    from mapping.wrist_tracker import WristTrackerConfig

    if settings.camera_intrinsics:
        intrinsics = camera_intrinsics.load(settings.camera_intrinsics)
    else:
        intrinsics = camera_intrinsics.estimate_intrinsics(*camera_size(settings.camera_size))
    calibration = (
        load_calibration(settings.workspace_calibration)
        if settings.workspace_calibration
        else DEFAULT_CALIBRATION
    )
    workspace = WorkspaceMap(
        WorkspaceMapConfig(calibration=calibration, motion_scale=settings.motion_scale)
    )
    landmarks = HandLandmarkerConfig(hand=settings.tracked_hand, model=settings.hand_model)
    tracker_config = WristTrackerConfig(landmarks=landmarks)
    camera = parse_driver_spec(settings.camera_driver, "camera")
    frames = None
    if settings.record_demos and settings.demo_frame_width > 0:
        frames = FrameSampling(settings.demo_frame_every, settings.demo_frame_width)
    kinematics = (
        SDA5F_PALM_KINEMATICS if tool0_T_palm is None else ArmKinematics(tool0_T_tool=tool0_T_palm)
    )
    ik = ArmIK(kinematics=kinematics)
    # The wrist channel runs in the tracking process: no IK beside the glove path. The clutch
    # anchors on the IK's own palm.
    channel = WristChannelParts(workspace, ik, ik.forward)
    tracking = TrackingProcess(camera, intrinsics, tracker_config, frames=frames, channel=channel)
    assert tracking.channel is not None
    return tracking, tracking.channel
