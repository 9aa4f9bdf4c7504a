"""`atconsole calibrate workspace`: the camera -> arm base transform from poses the operator
holds (server/calibration/workspace_session.py). The robot does not move."""

from __future__ import annotations

import argparse
import logging
import sys
import time

from drivers import parse_driver_spec
from drivers.errors import DriverError

logger = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--camera", required=True, help='camera driver: a type name or JSON ({"type": ...})'
    )
    parser.add_argument("--intrinsics", default="", help="file from `atconsole calibrate camera`")
    parser.add_argument("--camera-size", default="640x480", help="frame size without --intrinsics")
    parser.add_argument("--hand", default="any", help="tracked hand: Left, Right or any")
    parser.add_argument("--model", default="lite", help="landmark model: lite or full")
    parser.add_argument("--reach", type=float, default=0.08, help="robot offset per pose (m)")
    parser.add_argument("--samples", type=int, default=15, help="observations averaged per pose")
    parser.add_argument(
        "--max-spread",
        type=float,
        default=0.015,
        help="largest distance (m) of a pose's samples from their mean before it is refused",
    )
    parser.add_argument(
        "--hold", type=float, default=None, help="record each pose S s after showing it (no Enter)"
    )
    parser.add_argument("--out", required=True, help="calibration file to write (JSON)")


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def run(args: argparse.Namespace) -> int:
    from mapping import camera_intrinsics
    from mapping.arm_kinematics import ArmKinematics
    from mapping.hand_landmarks import HandLandmarkerConfig
    from mapping.wrist_tracker import WristTrackerConfig
    from operator_ui import default_cell_path, load_cell
    from server.calibration.workspace_session import (
        WorkspaceCalibrationError,
        WorkspaceCalibrationSession,
    )
    from server.teleop.tracking_process import TrackingProcess
    from server.teleop.wrist_setup import camera_size

    try:
        camera = parse_driver_spec(args.camera, "camera")
        intrinsics = (
            camera_intrinsics.load(args.intrinsics)
            if args.intrinsics
            else camera_intrinsics.estimate_intrinsics(*camera_size(args.camera_size))
        )
        landmarks = HandLandmarkerConfig(hand=args.hand, model=args.model)
        config = WristTrackerConfig(landmarks=landmarks)
        cell = load_cell(default_cell_path())
        palm = ArmKinematics(tool0_T_tool=cell.tool0_T_palm)
        home = palm.forward(cell.home_arm_positions, tool=True)[:3, 3]
        tracking = TrackingProcess(camera, intrinsics, config)
        tracking.start()
    except (DriverError, ValueError, OSError) as e:
        logger.error("%s", e)
        return 2
    try:
        session = WorkspaceCalibrationSession(
            tracking, home, args.reach, args.samples, max_spread=args.max_spread
        )
        while not session.done:
            _say(session.prompt())
            if args.hold is not None:
                time.sleep(args.hold)
            elif input("  Enter = record, q = quit: ").strip().lower() == "q":
                return 1
            try:
                pose = session.record()
            except WorkspaceCalibrationError as e:
                _say(f"  not recorded: {e}")
                if args.hold is not None:
                    return 1
                continue
            _say(f"  recorded (spread {pose.spread * 1000:.1f} mm)")
        try:
            calibration = session.save(args.out)
        except WorkspaceCalibrationError as e:
            _say(f"calibration failed: {e}")
            return 1
    finally:
        tracking.stop()
    _say(
        f"written to {args.out}: scale {calibration.scale:.3f}, residual RMS "
        f"{calibration.rms * 1000:.1f} mm over {len(calibration.residuals)} poses"
    )
    return 0
