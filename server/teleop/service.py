"""Teleoperation as the console runs it: builds the loop from the settings, starts and stops it,
and passes the operator's switches through (HTTP routes and the scene's panel share it)."""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drivers import build_driver, parse_driver_spec
from drivers.arm.arm import ArmDriver
from drivers.errors import DriverError
from drivers.hand.hand import HandDriver
from mapping import lut_file
from server.finger_calibration_service import lookup_path
from server.settings import Settings
from server.teleop.latency import CAMERA_STAGES, GLOVE_STAGES
from server.teleop.loop import TeleopLoop
from server.teleop.wrist_channel import WristChannel

logger = logging.getLogger(__name__)


class TeleopError(RuntimeError):
    """Teleoperation cannot start (a device or a file is missing or broken)."""


def camera_size(text: str) -> tuple[int, int]:
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError as e:
        raise TeleopError(f"camera_size must look like 640x480, got {text!r}") from e
    return width, height


def _wrist_parts(settings: Settings) -> tuple[Any, WristChannel]:
    """The tracking process and the wrist channel for `settings.camera_driver`."""
    from mapping import camera_intrinsics
    from mapping.arm_ik import ArmIK
    from mapping.arm_kinematics import base_T_palm
    from mapping.hand_landmarks import HandLandmarkerConfig
    from mapping.workspace import (
        DEFAULT_CALIBRATION,
        WorkspaceMap,
        WorkspaceMapConfig,
        load_calibration,
    )
    from mapping.wrist_tracker import WristTrackerConfig
    from server.teleop.wrist_source import TrackingProcess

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
    tracking = TrackingProcess(camera, intrinsics, tracker_config)
    return tracking, WristChannel(workspace, ArmIK(), base_T_palm)


class TeleopService:
    """One teleoperation session at a time over the console's arm and hand drivers."""

    def __init__(
        self,
        settings: Settings,
        arm: ArmDriver,
        hand: HandDriver,
        before_start: Callable[[], None] = lambda: None,
        busy: Callable[[], str | None] = lambda: None,
    ) -> None:
        """`before_start()` runs once the inputs are up; `busy()` names another user of the
        hand (e.g. a finger calibration) that blocks starting, or None."""
        self.settings, self.arm, self.hand = settings, arm, hand
        self._before_start, self._busy = before_start, busy
        self._lock = threading.Lock()
        self.loop: TeleopLoop | None = None
        self._glove: Any = None
        self._tracking: Any = None
        self.last_error: str | None = None
        self.lookup_path: Path | None = None

    @property
    def running(self) -> bool:
        return self.loop is not None and self.loop.running

    def start(self) -> None:
        """Connect the glove (and the camera's tracking process) and start the loop; the robot
        moves only once the deadman is held."""
        with self._lock:
            if self.running:
                return
            reason = self._busy()
            if reason:
                raise TeleopError(f"teleoperation not started: {reason}")
            try:
                self._start()
            except (DriverError, OSError, ValueError) as e:
                self._release_inputs()
                self.last_error = f"teleoperation not started: {e}"
                raise TeleopError(self.last_error) from e
            self.last_error = None

    def _start(self) -> None:
        settings = self.settings
        self.lookup_path = lookup_path(settings)
        lookup = lut_file.load(self.lookup_path)
        self._glove = build_driver("glove", parse_driver_spec(settings.glove_driver, "glove"))
        self._glove.connect()
        wrist = None
        if settings.camera_driver:
            self._tracking, wrist = _wrist_parts(settings)
            self._tracking.start()
        self._before_start()
        self.loop = TeleopLoop(
            arm=self.arm,
            hand=self.hand,
            glove=self._glove,
            lookup=lookup,
            wrist_source=self._tracking,
            wrist=wrist,
        )
        self.loop.start()

    def stop(self) -> None:
        with self._lock:
            if self.loop is not None:
                self.loop.stop()
            self._release_inputs()

    def _release_inputs(self) -> None:
        for device, close in ((self._tracking, "stop"), (self._glove, "disconnect")):
            if device is not None:
                try:
                    getattr(device, close)()
                except Exception:  # one input failing to close must not keep the other open
                    logger.exception("closing a teleoperation input failed")
        self._tracking = self._glove = None

    # -- operator switches (the e-stop also works while stopped: it stops the arm) ----------

    def press_estop(self) -> None:
        if self.loop is not None:
            self.loop.controls.press_estop()
        try:
            self.arm.stop()
        except DriverError as e:
            logger.error("e-stop: arm stop failed: %s", e)

    def _controls(self):
        if self.loop is None:
            raise TeleopError("teleoperation is not running: start it first")
        return self.loop.controls

    def set_deadman(self, held: bool, lease: float | None = None) -> None:
        if held:
            self._controls().press_deadman(lease)
        elif self.loop is not None:
            self.loop.controls.release_deadman()

    def rearm(self) -> None:
        self._controls().request_rearm()

    def clear_fault(self) -> None:
        self._controls().request_clear_fault()

    def set_clutch(self, engaged: bool) -> None:
        if self.loop is None or self.loop.wrist is None:
            raise TeleopError("no camera channel: set ATCONSOLE_CAMERA_DRIVER to track the wrist")
        if engaged:
            self.loop.wrist.engage_clutch()
        else:
            self.loop.wrist.release_clutch()

    def status(self) -> dict[str, Any]:
        """State, counts and per-stage latency (ms) for the API and the panel."""
        loop = self.loop
        out: dict[str, Any] = {"running": self.running, "last_error": self.last_error}
        if loop is None:
            return out
        out["finger_lut"] = str(self.lookup_path)
        out |= loop.status().as_dict()
        out["running"] = self.running
        out["latency_ms"] = {
            name: summary.as_dict()
            for name, summary in loop.latency.summary((*GLOVE_STAGES, *CAMERA_STAGES)).items()
        }
        if self._tracking is not None:
            out["tracker_rejections"] = dict(self._tracking.rejections)
        if loop.wrist is not None:
            out["wrist_outcomes"] = dict(loop.wrist.outcomes)
        return out
