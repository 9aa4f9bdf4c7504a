"""The teleoperation loop: glove -> pulses -> hand, camera -> IK -> arm, through the safety layer.

Threads:

* glove: wakes on every glove frame, maps it through the lookup tables (eq. 4 -> eq. 3) and runs
  a control cycle at once (the loop runs at the glove rate);
* camera: wakes on every wrist observation (server/teleop/wrist_source.py: camera frame ->
  landmarks -> PnP -> filter, in this process or a child process), runs the wrist channel
  (workspace map, IK) and runs a control cycle with the new arm target at once;
* watchdog: runs a cycle whenever none ran for `cycle_period` s, so a silent input is held
  within `SafetyLimits.max_input_age` (+ one period) even when nothing arrives;
* arm writer (server/teleop/arm_writer.py): sends approved arm setpoints off the cycle.

A control cycle passes the latest hand and arm targets, the operator's deadman, the console's
latch (server/motion_latch.py: e-stop and driver faults, which the loop reads and reports to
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
from dataclasses import dataclass, field, replace

from drivers.arm.arm import ArmDriver
from drivers.errors import DriverError, MotionHaltedError, TargetExpiredError
from drivers.glove.glove import GloveDriver
from drivers.hand.hand import HandDriver, PulseCommand
from mapping.finger_lut import FingerLookup, LutInputError, MappingState, map_glove_to_pulses
from server import safety
from server.motion_latch import LatchState, MotionLatch
from server.teleop.arm_writer import ArmSetpoint, ArmWriter
from server.teleop.controls import OperatorControls
from server.teleop.latency import LatencyLog
from server.teleop.records import HandInput, HoldRecord, TeleopStatus, WrittenCommand
from server.teleop.wrist_channel import ArmInput, WristChannel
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
        wrist: WristChannel | None = None,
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
        limits = self.config.limits
        self.commands: deque[WrittenCommand] = deque(maxlen=self.config.history)
        self.holds: deque[HoldRecord] = deque(maxlen=self.config.history)
        self._state = safety.SafetyState()
        self._cycle_lock = threading.Lock()
        self._hand_input: HandInput | None = None
        self._arm_input: ArmInput | None = None
        self._mapping_state = MappingState()
        self._restart_arm = threading.Event()
        self._tripped: str | None = None  # the latch engaged since the last cycle: why
        self._trip_lock = threading.Lock()
        self._last_cycle = -math.inf
        self._moving = False
        self._hold_reason: str | None = "not started"
        self._last_hand_sent: tuple[int, ...] | None = None
        # Only a loop that drives the arm talks to it (reads, points, stops).
        self._arm_writer = (
            ArmWriter(
                arm,
                self._arm_written,
                self._driver_error,
                clock,
                max_input_age=limits.max_input_age,
                lead=self.config.arm_lead,
                on_restart=self._restart_arm.set,
            )
            if self.arm_active and arm is not None
            else None
        )
        self._arm_q: tuple[float, ...] | None = None
        self._cycles = self._arm_commands = self._hand_commands = self._rejected_glove = 0
        self._hand_stale = self._hand_refused = 0
        self._running = threading.Event()
        self._threads: list[threading.Thread] = []

    # -- life cycle --------------------------------------------------------------------------

    @property
    def channels(self) -> tuple[str, ...]:
        return tuple(n for n, on in (("hand", self.hand_active), ("arm", self.arm_active)) if on)

    @property
    def arm_writer(self) -> ArmWriter | None:
        return self._arm_writer

    def start(self) -> None:
        if self._running.is_set():
            return
        self._running.set()
        if self.config.switch_interval is not None:
            sys.setswitchinterval(self.config.switch_interval)
        if self._arm_writer is not None:
            self._arm_writer.start()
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
        self._stop_arm()
        if self._arm_writer is not None:
            self._arm_writer.close()
        self._moving, self._hold_reason = False, "stopped"
        logger.info("teleoperation stopped")

    @property
    def running(self) -> bool:
        return self._running.is_set()

    def _on_latch(self, state: LatchState) -> None:
        """The console's latch changed (any thread): halt the drivers at once while engaged,
        let them accept motion again once released (the safety layer still holds until the
        deadman is pressed again)."""
        if state.engaged:
            # Even if it is released again before the next cycle, that cycle holds: the limiter
            # restarts from rest where the halted arm stopped.
            with self._trip_lock:
                self._tripped = "estop" if state.estop else "fault"
            if self._arm_writer is not None:
                self._arm_writer.emergency_halt()
            if self.hand_active and self.hand is not None:
                _quietly(self.hand.halt, "hand halt")
            return
        if self._arm_writer is not None and self.arm is not None:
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
            self._hand_input = HandInput(pulses, frame.stamp, frame.frame_index)
            self._cycle(
                "glove", {"glove_pickup": picked - frame.stamp, "lookup": lookup_s}, frame.stamp
            )

    def _camera_loop(self) -> None:
        assert self.wrist_source is not None and self.wrist is not None
        while self._running.is_set():
            try:
                observation = self.wrist_source.next_observation(0.1)
            except DriverError as e:
                self._driver_error(f"wrist tracking failed: {e}")
                time.sleep(0.1)
                continue
            if observation is None:
                continue  # not tracked: no new target (the watchdog holds when it gets old)
            try:
                arm_input = self.wrist.follow(observation, self._arm_q)
            except ValueError as e:  # a non-finite pose or target: never becomes a command
                logger.warning("wrist observation rejected: %s", e)
                continue
            self._arm_input = arm_input
            self._cycle("camera", arm_input.timings, observation.stamp)

    def _watchdog(self) -> None:
        period = self.config.cycle_period
        while self._running.is_set():
            time.sleep(period / 2.0)
            if self._clock() - self._last_cycle >= period:
                self._cycle("watchdog", {}, None)

    # -- one control cycle -------------------------------------------------------------------

    def _input_stamp(self, hand_in: HandInput | None, arm_in: ArmInput | None) -> float:
        """The oldest stamp over the active channels (-inf if one has no input yet)."""
        stamps = []
        if self.hand_active:
            stamps.append(hand_in.stamp if hand_in else -math.inf)
        if self.arm_active:
            stamps.append(arm_in.stamp if arm_in else -math.inf)
        return min(stamps)

    def _read_measured(self, resuming: bool) -> tuple[tuple | None, tuple | None]:
        arm_q = hand_p = None
        try:
            if self.arm_active and self.arm is not None:
                arm_q = self.arm.read_state().positions
                self._arm_q = arm_q
            if self.hand_active and resuming and self.hand is not None:
                hand_p = self.hand.read_state().pulses  # a bus transaction: only when needed
        except DriverError as e:
            self._driver_error(f"state read failed: {e}")
        return arm_q, hand_p

    def _cycle(self, trigger: str, timings: dict[str, float], input_stamp: float | None) -> None:
        with self._cycle_lock:
            # Inputs first, then the clock: an input stored by another thread meanwhile is then
            # never younger than `now` (which the safety layer would hold as from the future).
            hand_in, arm_in = self._hand_input, self._arm_input
            now = self._clock()
            self._last_cycle = now
            self._cycles += 1
            deadman = self.controls.deadman_held(now)
            latch = self.latch.state
            state = replace(self._state, estop_latched=latch.estop, fault=latch.fault)
            if self._restart_arm.is_set():  # the arm ran out of points: restart from rest
                self._restart_arm.clear()
                state = replace(state, last_arm_velocity=None)
            with self._trip_lock:
                tripped, self._tripped = self._tripped, None
            if tripped is not None:
                self._state = replace(state, last_time=None, last_arm_velocity=None,
                                      approaching=False)  # fmt: skip
                self._hold(tripped, now, self._input_stamp(hand_in, arm_in))
                return
            arm_measured, hand_measured = self._read_measured(state.last_time is None)
            resume_from = None
            if self._arm_writer is not None and state.last_arm_velocity is None:
                resume_from = self._arm_writer.resume_point()
            cycle_stamp = self._input_stamp(hand_in, arm_in)
            inputs = safety.SafetyInputs(
                arm_target=arm_in.q if (self.arm_active and arm_in) else None,
                hand_target=hand_in.pulses if (self.hand_active and hand_in) else None,
                input_stamp=cycle_stamp,
                deadman=deadman,
                arm_measured=arm_measured,
                hand_measured=hand_measured,
                arm_resume_from=resume_from,
                arm_step=trigger == "camera",  # one limiter step per point the arm gets
            )
            started = time.perf_counter()
            decision, self._state, _ = safety.step(state, inputs, now, self.config.limits)
            safety_s = time.perf_counter() - started
            if isinstance(decision, safety.Hold):
                self._hold(decision.reason.value, now, cycle_stamp)
                return
            self._moving, self._hold_reason = True, None
            camera_stamp = arm_in.stamp if arm_in else None
            # The arm gets one point per wrist observation (camera cycles): a controller
            # consumes trajectory points at its own pace, and streaming every glove cycle would
            # queue them ahead of the operator. Glove cycles still pass the arm target through
            # the safety layer, so its limiter (and its clock, which times the points) runs on.
            if trigger == "camera" and decision.arm is not None and self._arm_writer is not None:
                self._arm_writer.submit(
                    ArmSetpoint(
                        decision.arm,
                        now,
                        cycle_stamp,
                        self._state.motion_time,
                        self._state.motion_epoch,
                        self._state.motion_origin,
                        camera_stamp,
                        {**timings, "safety": safety_s},
                    )
                )
            if decision.hand is not None and decision.hand != self._last_hand_sent:
                self._write_hand(decision.hand, trigger, timings, input_stamp, safety_s, now,
                                 cycle_stamp, hand_in.stamp if hand_in else None,
                                 camera_stamp)  # fmt: skip

    def _write_hand(
        self,
        pulses: tuple[int, ...],
        trigger: str,
        timings: dict[str, float],
        input_stamp: float | None,
        safety_s: float,
        decided_at: float,
        cycle_stamp: float,
        glove_stamp: float | None,
        camera_stamp: float | None,
    ) -> None:
        assert self.hand is not None
        deadline = cycle_stamp + self.config.limits.max_input_age
        sent_at = self._clock()
        if not sent_at <= deadline:
            self._hand_stale += 1
            return
        started = time.perf_counter()
        try:
            self.hand.send_pulses(PulseCommand.from_sequence(pulses, deadline=deadline))
        except TargetExpiredError:
            self._hand_stale += 1
            return
        except MotionHaltedError:
            self._hand_refused += 1  # the latch engaged meanwhile: the next cycle holds
            return
        except (DriverError, ValueError) as e:
            self._driver_error(f"hand command refused: {e}")
            self._hold("fault", decided_at, cycle_stamp)
            return
        write_s = time.perf_counter() - started
        written_at = self._clock()
        self._last_hand_sent = pulses
        self._hand_commands += 1
        self.commands.append(
            WrittenCommand(
                decided_at,
                sent_at,
                written_at,
                None,
                pulses,
                glove_stamp,
                camera_stamp,
                cycle_stamp,
            )  # fmt: skip
        )
        if trigger == "glove" and input_stamp is not None:
            self.latency.record_all(timings)
            self.latency.record("safety", safety_s)
            self.latency.record("hand_write", write_s)
            self.latency.record("glove_to_hand", written_at - input_stamp)

    def _arm_written(
        self, setpoint: ArmSetpoint, write_s: float, sent_at: float, written_at: float
    ) -> None:
        """The arm writer sent `setpoint` (on its thread)."""
        self._arm_commands += 1
        self.commands.append(
            WrittenCommand(
                setpoint.decided_at,
                sent_at,
                written_at,
                setpoint.q,
                None,
                None,
                setpoint.camera_stamp,
                setpoint.input_stamp,
            )  # fmt: skip
        )
        if setpoint.timings and setpoint.camera_stamp is not None:
            self.latency.record_all(setpoint.timings)
            self.latency.record("arm_write", write_s)
            self.latency.record("camera_to_arm", written_at - setpoint.camera_stamp)

    def _driver_error(self, message: str) -> None:
        """A driver refused a command or failed (any thread): latched in the console's latch at
        once, which halts the drivers; every cycle then holds until the operator clears it."""
        logger.error("teleoperation: %s", message)
        self.latch.report_fault(message)

    def _hold(self, reason: str, now: float, input_stamp: float) -> None:
        if self._moving or reason != self._hold_reason:
            self.holds.append(HoldRecord(now, reason, input_stamp))
        if self._moving:
            self._stop_arm()
        self._moving, self._hold_reason = False, reason

    def _stop_arm(self) -> None:
        if self._arm_writer is not None:
            self._arm_writer.halt()

    # -- operator ----------------------------------------------------------------------------

    @property
    def stale_at_write(self) -> int:
        """Commands dropped because their input was too old when they reached the driver."""
        arm = self._arm_writer.stats.expired if self._arm_writer is not None else 0
        return arm + self._hand_stale

    def status(self) -> TeleopStatus:
        state = self._state
        latch = self.latch.state
        arm_in = self._arm_input
        return TeleopStatus(
            running=self.running,
            channels=self.channels,
            moving=self._moving,
            hold_reason=self._hold_reason,
            deadman=self.controls.deadman_held(),
            estop_latched=latch.estop,
            fault=latch.fault,
            clutch_engaged=self.wrist.clutch_engaged if self.wrist else False,
            arm_reason=arm_in.reason if arm_in else "",
            cycles=self._cycles,
            arm_commands=self._arm_commands,
            hand_commands=self._hand_commands,
            rejected_glove_frames=self._rejected_glove,
            stale_at_write=self.stale_at_write,
            safety_counts=dict(state.counts),
        )


def _quietly(call: Callable[[], None], what: str) -> None:
    try:
        call()
    except DriverError as e:
        logger.error("%s failed: %s", what, e)
