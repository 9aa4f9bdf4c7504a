"""The teleoperation loop: glove -> pulses -> hand, camera -> IK -> arm, through the safety layer.

Threads:

* glove: wakes on every glove frame, maps it through the lookup tables (eq. 4 -> eq. 3) and runs
  a control cycle at once (the loop runs at the glove rate);
* camera: wakes on every wrist observation (server/teleop/wrist_source.py: camera frame ->
  landmarks -> PnP -> filter, in this process or a child process), takes its arm target from
  the wrist channel (workspace map, IK: here, or already run in the tracking process) and runs
  a control cycle with it at once;
* watchdog: runs a cycle whenever none ran for `cycle_period` s, and one the moment the
  oldest input turns older than `SafetyLimits.max_input_age`, so a silent input is held at
  once even when nothing arrives;
* arm writer (server/teleop/arm_writer.py): sends approved arm setpoints off the cycle.

A control cycle passes the latest hand and arm targets, the operator's deadman, the console's
latch (server/safety/latch.py: e-stop and driver faults, which the loop reads and reports to
but never owns) and the measured state to `server.safety.step`; the input stamp of the cycle
is the OLDEST stamp over the active channels, so one stale input holds the whole robot and an
old target is never replayed. Every command carries that stamp and is dropped (and counted) if
it is older than `max_input_age` when it reaches its driver. On the first Hold after motion the
arm is stopped; when the latch engages, the drivers are halted at once (from the thread that
engaged it). Each written command is recorded with the stamps of the inputs it came from, and
every stage's duration goes to the LatencyLog (stage names in server/teleop/latency.py).
"""

from __future__ import annotations

import logging
import math
import sys
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from drivers.arm.arm import ArmDriver
from drivers.errors import DriverError
from drivers.glove.glove import GloveDriver
from drivers.hand.hand import HandDriver
from mapping.finger_lut import FingerLookup, LutInputError, MappingState, map_glove_to_pulses
from server.safety import step as safety
from server.safety.latch import LatchState, MotionLatch
from server.teleop.arm_writer import ArmWriter
from server.teleop.control_cycle import ControlCycle, CycleSink
from server.teleop.controls import OperatorControls
from server.teleop.heap import freeze_heap
from server.teleop.latency import LatencyLog
from server.teleop.records import HandInput, HoldRecord, TeleopStatus, WrittenCommand
from server.teleop.wrist_channel import WristFollower
from server.teleop.wrist_source import WristSource

logger = logging.getLogger(__name__)

__all__ = ["HandInput", "HoldRecord", "TeleopConfig", "TeleopLoop", "TeleopStatus",
           "WrittenCommand"]  # fmt: skip


@dataclass(frozen=True)
class TeleopConfig:
    """Loop settings; `limits` are the safety layer's."""

    limits: safety.SafetyLimits = field(default_factory=safety.SafetyLimits)
    hysteresis: float = 0.02  # rad, lookup-table hysteresis (mapping/finger_lut.py)
    cycle_period: float = 0.01  # s, longest time without a control cycle
    # s, the interpreter's thread switch interval while the loop runs (process-wide; Python's
    # default 5 ms lets a busy thread, e.g. IK, delay a glove frame's cycle by up to 5 ms)
    switch_interval: float | None = 0.0005
    history: int = 2000  # written commands (and holds) kept for inspection
    arm_lead: float = 0.05  # s the arm waits at the start of each motion (arm_writer.py)


class TeleopLoop:
    """Runs the threads above over connected drivers; `start()` / `stop()`."""

    def __init__(
        self,
        *,
        arm: ArmDriver | None,
        hand: HandDriver | None,
        glove: GloveDriver | None,
        lookup: FingerLookup | None,
        wrist_source: WristSource | None = None,
        wrist: WristFollower | None = None,
        config: TeleopConfig | None = None,
        controls: OperatorControls | None = None,
        latch: MotionLatch | None = None,
        latency: LatencyLog | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """`latch`: the console's (a private in-memory one if None); `controls`: the
        console's deadman (a private one if None). Both outlive the loop."""
        self.config = config or TeleopConfig()
        self.arm, self.hand, self.glove, self.wrist_source = arm, hand, glove, wrist_source
        self.lookup, self.wrist = lookup, wrist
        self.controls = controls or OperatorControls(clock)
        self.latch = latch or MotionLatch()
        self.latency = latency or LatencyLog()
        self._clock = clock
        self.hand_active = glove is not None and hand is not None
        self.arm_active = wrist_source is not None and wrist is not None and arm is not None
        if self.hand_active and lookup is None:
            raise ValueError("the glove -> hand channel needs finger lookup tables")
        if not (self.hand_active or self.arm_active):
            raise ValueError(
                "teleoperation needs a glove and a hand, or a wrist source (camera) and an arm"
            )
        self._control = ControlCycle(
            arm=arm,
            hand=hand,
            arm_active=self.arm_active,
            hand_active=self.hand_active,
            limits=self.config.limits,
            arm_lead=self.config.arm_lead,
            history=self.config.history,
            controls=self.controls,
            latch=self.latch,
            latency=self.latency,
            clock=clock,
        )
        self._mapping_state = MappingState()
        self._rejected_glove = 0
        self._running = threading.Event()
        self._threads: list[threading.Thread] = []

    # -- life cycle --------------------------------------------------------------------------

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(n for n, on in (("hand", self.hand_active), ("arm", self.arm_active)) if on)

    @property
    def arm_writer(self) -> ArmWriter | None:
        return self._control.arm_writer

    @property
    def commands(self) -> deque[WrittenCommand]:
        """The commands written, oldest first (the last `config.history`)."""
        return self._control.commands

    @property
    def holds(self) -> deque[HoldRecord]:
        """When and why the loop started holding, oldest first."""
        return self._control.holds

    def start(self) -> None:
        if self._running.is_set():
            return
        self._running.set()
        if self.config.switch_interval is not None:
            sys.setswitchinterval(self.config.switch_interval)
        freeze_heap()
        if self.arm_writer is not None:
            self.arm_writer.start()
        self.latch.subscribe(self._on_latch)
        targets: list[tuple[str, Callable[[], None]]] = [("teleop-watchdog", self._watchdog)]
        if self.hand_active:
            targets.append(("teleop-glove", self._glove_loop))
        if self.arm_active:
            targets.append(("teleop-camera", self._camera_loop))
        self._threads = [threading.Thread(target=t, name=n, daemon=True) for n, t in targets]
        for thread in self._threads:
            thread.start()
        logger.info("teleoperation started (%s)", ", ".join(self.channels))

    def stop(self) -> None:
        """Stop the threads and the arm; the hand keeps its last position."""
        if not self._running.is_set():
            return
        self._running.clear()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads = []
        self.latch.unsubscribe(self._on_latch)
        self._control.stop_arm()
        if self.arm_writer is not None:
            self.arm_writer.close()
        self._control.moving, self._control.hold_reason = False, "stopped"
        logger.info("teleoperation stopped")

    @property
    def running(self) -> bool:
        return self._running.is_set()

    def set_sink(self, sink: CycleSink | None) -> None:
        """Hand every control cycle's CycleSample to `sink` (None: stop); the sink runs on the
        cycle's thread and must only enqueue (server/demos/recorder.py)."""
        self._control.sink = sink

    def report_fault(self, message: str) -> None:
        """A driver or input failed (any thread): latched in the console's latch at once."""
        self._control.driver_error(message)

    def _on_latch(self, state: LatchState) -> None:
        """The console's latch changed (any thread): halt the drivers at once while engaged,
        let them accept motion again once released (the safety layer still holds until the
        deadman is pressed again)."""
        if state.engaged:
            # Even if it is released again before the next cycle, that cycle holds: the limiter
            # restarts from rest where the halted arm stopped.
            self._control.trip("estop" if state.estop else "fault")
            if self.arm_writer is not None:
                self.arm_writer.emergency_halt()
            if self.hand_active and self.hand is not None:
                _quietly(self.hand.halt, "hand halt")
            return
        if self.arm_writer is not None and self.arm is not None:
            _quietly(self.arm.resume, "arm resume")
        if self.hand_active and self.hand is not None:
            _quietly(self.hand.resume, "hand resume")

    # -- input threads -----------------------------------------------------------------------

    def _glove_loop(self) -> None:
        assert self.glove is not None
        last_index: int | None = None
        while self._running.is_set():
            try:
                frame = self.glove.wait_for_frame(self.config.cycle_period, last_index)
            except DriverError:
                continue  # nothing new: the watchdog keeps cycling
            picked = self._clock()
            last_index = frame.frame_index
            started = time.perf_counter()
            try:
                pulses, self._mapping_state = map_glove_to_pulses(
                    self.lookup, frame, self._mapping_state, self.config.hysteresis
                )
            except LutInputError as e:
                self._rejected_glove += 1
                logger.warning("glove frame %d rejected: %s", frame.frame_index, e)
                continue
            lookup_s = time.perf_counter() - started
            self._control.hand_input = HandInput(pulses, frame.stamp, frame.frame_index, frame)
            self._cycle(
                "glove", {"glove_pickup": picked - frame.stamp, "lookup": lookup_s}, frame.stamp
            )

    def _camera_loop(self) -> None:
        assert self.wrist_source is not None and self.wrist is not None
        while self._running.is_set():
            try:
                observation = self.wrist_source.next_observation(0.1)
            except DriverError as e:
                self.report_fault(f"wrist tracking failed: {e}")
                time.sleep(0.1)
                continue
            if observation is None:
                continue  # not tracked: no new target (the watchdog holds when it gets old)
            self._control.wrist_observation = observation
            try:
                arm_input = self.wrist.follow(observation, self._control.arm_q)
            except ValueError as e:  # a non-finite pose or target: never becomes a command
                logger.warning("wrist observation rejected: %s", e)
                continue
            except DriverError as e:  # the tracking process's channel gave no result
                self.report_fault(f"wrist channel failed: {e}")
                continue
            self._control.arm_input = arm_input
            self._cycle("camera", arm_input.timings, observation.stamp)

    def _cycle(self, trigger: str, timings: dict[str, float], input_stamp: float | None) -> None:
        """One control cycle; an unexpected error in it (a driver bug, say) latches a fault
        instead of ending the thread, so the watchdog and the inputs keep cycling and holding."""
        try:
            self._control.run(trigger, timings, input_stamp)
        except Exception as e:  # noqa: BLE001 - the loop outlives any one cycle
            logger.exception("teleoperation: %s cycle failed", trigger)
            self.report_fault(f"{trigger} cycle failed: {type(e).__name__}: {e}")

    def _watchdog(self) -> None:
        """A cycle whenever none ran for `cycle_period`, and one right when the oldest input
        turns older than the watchdog age, so the hold does not wait for the next period."""
        period = self.config.cycle_period
        checked = -math.inf  # the input expiry a cycle already ran for
        while self._running.is_set():
            now = self._clock()
            expiry = self._control.input_expiry()
            wake = now + period / 2.0
            if checked < expiry and math.isfinite(expiry):
                wake = min(wake, expiry + 0.0002)
            time.sleep(max(0.0, wake - now))
            now = self._clock()
            due = checked < expiry <= now and math.isfinite(expiry)
            if due or now - self._control.last_cycle >= period:
                self._cycle("watchdog", {}, None)
                checked = max(checked, expiry) if due else checked

    # -- operator ----------------------------------------------------------------------------

    @property
    def stale_at_write(self) -> int:
        """Commands dropped because their input was too old when they reached the driver."""
        return self._control.stale_at_write

    def status(self) -> TeleopStatus:
        control = self._control
        latch = self.latch.state
        arm_in = control.arm_input
        return TeleopStatus(
            running=self.running,
            channels=self.channels,
            moving=control.moving,
            hold_reason=control.hold_reason,
            deadman=self.controls.deadman_held(),
            estop_latched=latch.estop,
            fault=latch.fault,
            clutch_engaged=self.wrist.clutch_engaged if self.wrist else False,
            arm_reason=arm_in.reason if arm_in else "",
            cycles=control.cycles,
            arm_commands=control.arm_commands,
            hand_commands=control.hand_commands,
            rejected_glove_frames=self._rejected_glove,
            stale_at_write=control.stale_at_write,
            safety_counts=dict(control.state.counts),
        )


def _quietly(call: Callable[[], None], what: str) -> None:
    try:
        call()
    except DriverError as e:
        logger.error("%s failed: %s", what, e)
