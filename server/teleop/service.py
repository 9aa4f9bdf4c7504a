"""Teleoperation as the console runs it: builds the loop from the settings, starts and stops it,
and passes the operator's switches through (HTTP routes and the scene's panel share it).

The service owns what outlives a loop: the console's motion latch (server/safety/latch.py),
the deadman and the control lease (server/safety/lease.py). The e-stop works whether or not a
loop runs: the latch halts the arm and hand drivers at once, and they refuse motion until the
latch is released (re-arm, fault clear). Starting while latched is refused with the reason.
Every action that can lead to motion (start, deadman, clutch, re-arm, fault clear) needs the
caller's credential (`current_credential()`) to hold control when a control lease is given; the
e-stop and stop need nothing.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from drivers import build_driver, parse_driver_spec
from drivers.arm.arm import ArmDriver
from drivers.errors import DriverError
from drivers.hand.hand import HandDriver
from mapping import lut_file
from server.core.client_identity import current_credential, current_name
from server.core.settings import Settings
from server.errors import ServerError
from server.safety.device_owner import DeviceBusyError, DeviceOwner
from server.safety.latch import LatchError, LatchState, MotionLatch
from server.safety.lease import ControlError, ControlLease
from server.safety.limits import SafetyLimits
from server.teleop.controls import OperatorControls
from server.teleop.errors import TeleopError
from server.teleop.latency import CAMERA_STAGES, GLOVE_STAGES
from server.teleop.loop import TeleopConfig, TeleopLoop
from server.teleop.lut_choice import lookup_path
from server.teleop.wrist_setup import wrist_parts

logger = logging.getLogger(__name__)

TELEOP_USER = "teleoperation"
ArmGuard = Callable[[tuple[float, ...]], str | None]


class SessionHooks(Protocol):
    """Told when a session starts (with the loop and the client who started it) and stops
    (server/demos/service.py records the episodes)."""

    def started(self, loop: TeleopLoop, operator: str) -> None: ...
    def stopped(self) -> None: ...


class TeleopService:
    """One teleoperation session at a time over the console's arm and hand drivers."""

    def __init__(
        self,
        settings: Settings,
        arm: ArmDriver | None,
        hand: HandDriver | None,
        before_start: Callable[[], None] = lambda: None,
        devices: DeviceOwner | None = None,
        latch: MotionLatch | None = None,
        control: ControlLease | None = None,
        arm_guard: Callable[[], ArmGuard | None] = lambda: None,
        hooks: SessionHooks | None = None,
        tool0_T_palm: Callable[[], NDArray[np.float64] | None] = lambda: None,
    ) -> None:
        """`before_start()` runs once the inputs are up; `devices`: who uses the arm and hand
        (a session claims them as TELEOP_USER; default: a claim of this service's own).
        `latch`: the console's (default: the one stored in the data directory); `control`: who
        may act (None: anyone).
        `arm_guard()` gives each session the cell's collision guard (SafetyLimits.arm_guard);
        `hooks` hear of each session's start and stop (the recorder of demonstrations);
        `tool0_T_palm()` gives the cell's hand mounting the wrist's IK solves for (None: the
        default mounting, sim.arm_urdf.tool0_T_palm).
        """
        self.hooks = hooks
        self.alignment: Callable[[], dict[str, Any] | None] = lambda: None
        """The live alignment onto the locked AT (operator_ui.alignment), set by the console."""
        self._tool0_T_palm = tool0_T_palm
        self._arm_guard = arm_guard
        self.settings, self.arm, self.hand = settings, arm, hand
        self._before_start = before_start
        self.devices = devices if devices is not None else DeviceOwner()
        self._lock = threading.Lock()
        # The operator's switches: a deadman press (control, latch and running checked, then
        # pressed), its release when control is lost, and a re-arm (deadman checked, latch
        # released) each run whole under it, so no check is stale when its action runs.
        self._switches = threading.RLock()
        self.loop: TeleopLoop | None = None
        self._glove: Any = None
        self._tracking: Any = None
        self.last_error: str | None = None
        self.lookup_path: Path | None = None
        self.controls = OperatorControls()
        self.control = control
        self.latch = latch if latch is not None else MotionLatch.in_data_dir(settings.data_dir)
        self.latch.subscribe(self._apply_latch)

    @property
    def running(self) -> bool:
        return self.loop is not None and self.loop.running

    def _apply_latch(self, state: LatchState) -> None:
        """Engaged: the drivers are halted and the deadman released; released: the drivers
        accept motion again (nothing moves until the deadman is pressed)."""
        for name, device in (("arm", self.arm), ("hand", self.hand)):
            if device is None:
                continue
            try:
                device.halt() if state.engaged else device.resume()
            except DriverError as e:
                logger.error("%s %s failed: %s", name, "halt" if state.engaged else "resume", e)
        if state.engaged:
            self.controls.release_deadman()

    def _require_control(self, action: str) -> None:
        if self.control is not None:
            try:
                self.control.check(current_credential(), action)
            except ControlError as e:
                raise TeleopError(str(e)) from e

    def start(self) -> None:
        """Connect the glove (and the camera's tracking process) and start the loop; the robot
        moves only once the deadman is held."""
        with self._lock:
            if self.running:
                return
            self._require_control("starting teleoperation")
            reason = self.latch.state.reason() or self.latch.storable_reason()
            if reason:
                raise TeleopError(f"teleoperation not started: {reason}")
            try:
                self.devices.claim(TELEOP_USER)
            except DeviceBusyError as e:
                raise TeleopError(f"teleoperation not started: {e}") from e
            self.controls.release_deadman()  # a new session never inherits a held enable
            try:
                self._start()
            except (DriverError, OSError, ValueError) as e:
                self._release_inputs()
                self.devices.release(TELEOP_USER)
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
            self._tracking, wrist = wrist_parts(settings, self._tool0_T_palm())
            self._tracking.start()
        self._before_start()
        config = TeleopConfig(limits=SafetyLimits(arm_guard=self._arm_guard()))
        self.loop = TeleopLoop(
            config=config,
            arm=self.arm,
            hand=self.hand,
            glove=self._glove,
            lookup=lookup,
            wrist_source=self._tracking,
            wrist=wrist,
            controls=self.controls,
            latch=self.latch,
        )
        if self.hooks is not None:  # before the first cycle: the episode has every one
            self._tell(lambda: self.hooks.started(self.loop, current_name()))
        self.loop.start()

    def _tell(self, call: Callable[[], None]) -> None:
        """A hook failing (a full disk, ...) must not stop or block teleoperation."""
        try:
            call()
        except (ServerError, OSError, ValueError):
            logger.exception("teleoperation session hook failed")

    def stop(self) -> None:
        """Stop the loop (anyone may); the deadman is released."""
        with self._lock:
            self.controls.release_deadman()
            if self.loop is not None:
                was_running = self.loop.running
                self.loop.stop()
                if was_running and self.hooks is not None:
                    self._tell(self.hooks.stopped)
            self._release_inputs()
            self.devices.release(TELEOP_USER)

    def _release_inputs(self) -> None:
        for device, close in ((self._tracking, "stop"), (self._glove, "disconnect")):
            if device is not None:
                try:
                    getattr(device, close)()
                except Exception:  # one input failing to close must not keep the other open
                    logger.exception("closing a teleoperation input failed")
        self._tracking = self._glove = None

    # -- operator switches ---------------------------------------------------------------------

    def press_estop(self, by: str | None = None) -> None:
        """Latch the e-stop (anyone, any time, running or not): the drivers halt at once."""
        self.latch.press_estop(by or current_name())
        self.release_deadman()  # also after a press that was being checked meanwhile

    def _require_running(self) -> TeleopLoop:
        if self.loop is None or not self.loop.running:
            raise TeleopError("teleoperation is not running: start it first")
        return self.loop

    def set_deadman(self, held: bool, lease: float | None = None) -> bool:
        """Press (for `lease` s, or until released) or release the deadman; True if motion is
        enabled now (running, not latched, held). A press is refused (TeleopError) without
        control, while not running and while the latch is engaged."""
        if not held:
            self.controls.release_deadman()  # anyone may release it, at once
            return False
        with self._switches:
            self._require_control("enabling motion")
            reason = self.latch.state.reason()
            if reason:
                raise TeleopError(f"enabling motion refused: {reason}")
            self._require_running()
            self.controls.press_deadman(lease)
            return self.motion_enabled()

    def motion_enabled(self) -> bool:
        """The console's own view: teleoperation runs, nothing is latched, the deadman held."""
        return self.running and not self.latch.engaged and self.controls.deadman_held()

    def release_deadman(self) -> None:
        """Released now, and again once a press being checked has finished (control lost)."""
        self.controls.release_deadman()
        with self._switches:
            self.controls.release_deadman()

    def rearm(self) -> None:
        """Release the e-stop latch (refused while the deadman is held)."""
        with self._switches:
            self._require_control("re-arming")
            try:
                self.latch.rearm(self.controls.deadman_held())
            except LatchError as e:
                raise TeleopError(str(e)) from e

    def clear_fault(self) -> None:
        """Recover the faulted drivers (reopen a MotoROS link, reset a Modbus hand), then
        release the fault latch; refused while the deadman is held or if a driver stays
        faulted."""
        self._require_control("clearing a fault")
        if self.latch.state.fault is None:
            return
        if self.latch.state.estop:  # recovering powers the hand (servo on): not while e-stopped
            raise TeleopError("fault clear refused: the e-stop is latched (re-arm it first)")
        if self.controls.deadman_held():
            raise TeleopError("fault clear refused: release the enable switch (deadman) first")
        try:
            _recover(self.arm, "fault", "reconnect")
            _recover(self.hand, "faulted", "reset_fault")
        except DriverError as e:
            raise TeleopError(f"fault not cleared: a driver is still faulted: {e}") from e
        try:
            self.latch.clear_fault(self.controls.deadman_held())
        except LatchError as e:
            raise TeleopError(str(e)) from e

    def set_clutch(self, engaged: bool) -> None:
        if engaged:
            self._require_control("engaging the clutch")
        if self.loop is None or self.loop.wrist is None:
            raise TeleopError("no camera channel: set ATCONSOLE_CAMERA_DRIVER to track the wrist")
        if engaged:
            self.loop.wrist.engage_clutch()
        else:
            self.loop.wrist.release_clutch()

    def status(self) -> dict[str, Any]:
        """State, latch, control, counts and per-stage latency (ms) for the API and the panel."""
        loop = self.loop
        latch = self.latch.state
        out: dict[str, Any] = {
            "running": self.running,
            "last_error": self.last_error,
            "estop_latched": latch.estop,
            "fault": latch.fault,
            "latch": self.latch.as_dict(),
            "motion_enabled": self.motion_enabled(),
            "alignment": self.alignment(),
        }
        if self.control is not None:
            out["control"] = self.control.as_dict(current_credential())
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


def _recover(device: Any, faulted: str, method: str) -> None:
    """Call `device.<method>()` if `device.<faulted>` says it is faulted."""
    if device is not None and getattr(device, faulted, None):
        getattr(device, method)()
