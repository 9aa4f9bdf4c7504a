"""Finger calibration from the console: one session at a time on the console's hand and a glove
built from the settings; the finished tables are saved in the data directory and used by the
next teleoperation start."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drivers import build_driver, parse_driver_spec
from drivers.errors import DriverError
from drivers.hand.hand import HandDriver
from mapping import finger_calibration as calib
from mapping import lut_file
from server.calibration.finger_session import FingerCalibrationSession
from server.core.settings import Settings
from server.errors import ConsoleError
from server.safety.device_owner import DeviceBusyError, DeviceOwner
from server.teleop.lut_choice import lookup_path
from sim.hand_spec import ACTUATOR_NAMES

FINGER_USER = "a finger calibration"


class CalibrationServiceError(ConsoleError):
    """The request does not fit the session's state (none running, one already running...)."""


class FingerCalibrationService:
    def __init__(
        self,
        settings: Settings,
        hand: HandDriver,
        devices: DeviceOwner,
        before_start: Callable[[], None] = lambda: None,
        guard: Callable[[], None] = lambda: None,
    ) -> None:
        """`devices`: who uses the arm and hand (a session claims them as FINGER_USER, so it
        never runs beside teleoperation);
        `before_start()` runs before the hand is first commanded (stops the idle demo);
        `guard()` raises a ConsoleError when the caller may not move the hand (control)."""
        self.settings, self.hand = settings, hand
        self._guard = guard
        self.devices, self._before_start = devices, before_start
        self._lock = threading.Lock()
        self.session: FingerCalibrationSession | None = None
        self._glove: Any = None
        self.last_saved: Path | None = None
        self.last_report: calib.CalibrationReport | None = None

    def start(
        self,
        actuators: list[str] | None = None,
        flex_step: int = 250,
        thumb_step: int = 125,
        samples: int = 10,
    ) -> None:
        self._check_guard()
        with self._lock:
            if self.session is not None:
                raise CalibrationServiceError("a finger calibration is already running")
            plan = calib.sweep_plan(
                actuators or ACTUATOR_NAMES, flex_step, thumb_step, True, samples
            )
            try:
                self.devices.claim(FINGER_USER)
            except DeviceBusyError as e:
                raise CalibrationServiceError(f"finger calibration not started: {e}") from e
            try:
                base = lut_file.load(lookup_path(self.settings))
                glove = build_driver(
                    "glove", parse_driver_spec(self.settings.glove_driver, "glove")
                )
                glove.connect()
                self._glove = glove
                self._before_start()
                self.session = FingerCalibrationSession(self.hand, glove, plan, base)
                self.session.present()
            except BaseException:
                self._close()
                raise

    def _check_guard(self) -> None:
        try:
            self._guard()
        except ConsoleError as e:
            raise CalibrationServiceError(str(e)) from e

    def _session(self) -> FingerCalibrationSession:
        self._check_guard()
        if self.session is None:
            raise CalibrationServiceError("no finger calibration running: start one first")
        return self.session

    def record(self) -> None:
        self._session().record()

    def skip(self) -> None:
        self._session().skip()

    def finish(self) -> Path:
        """Save the tables (data_dir/luts/fingers-<UTC time>.json) and end the session."""
        with self._lock:
            session = self._session()
            folder = self.settings.data_dir / "luts"
            folder.mkdir(parents=True, exist_ok=True)
            path = folder / time.strftime("fingers-%Y%m%dT%H%M%SZ.json", time.gmtime())
            result = session.save(path)
            self.last_saved, self.last_report = path, result.report
            self._close()
            return path

    def cancel(self) -> None:
        with self._lock:
            self._close()

    def _close(self) -> None:
        if self._glove is not None:
            try:
                self._glove.disconnect()
            except DriverError:
                pass
        self.session = self._glove = None
        self.devices.release(FINGER_USER)

    def status(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "running": self.session is not None,
            "last_saved": str(self.last_saved) if self.last_saved else None,
            "last_issues": list(self.last_report.issues()) if self.last_report else [],
        }
        if self.session is not None:
            done, total = self.session.progress
            out |= {"prompt": self.session.prompt(), "done_steps": done, "steps": total}
        return out
