"""One control cycle of the teleoperation loop: inputs -> safety step -> commands, and what
the cycles recorded (server/teleop/loop.py runs the threads that call it).

A cycle reads the newest hand and arm inputs, the deadman, the console's latch (mirrored into
the safety state) and the measured joints, runs `server.safety.step`, then submits the arm
setpoint (camera cycles) and writes the hand pulses, each with the stamp of the oldest input
it came from as its deadline. With a `sink` (a recorder), every cycle ends by handing it a
CycleSample (references only: the sink must not block). A latch engaged since the previous
cycle (`trip`) makes the next cycle hold and restart the limiter from rest, even if the latch
was released meanwhile.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import replace

from drivers.arm.arm import ArmDriver
from drivers.errors import DriverError
from drivers.hand.hand import HandDriver
from server.safety import step as safety
from server.safety.latch import MotionLatch
from server.teleop.arm_writer import ArmSetpoint, ArmWriter
from server.teleop.command_log import CommandLog, HandDecision
from server.teleop.controls import OperatorControls
from server.teleop.cycle_notes import CycleNotes
from server.teleop.hand_writer import HandWriteFailed, HandWriter
from server.teleop.latency import LatencyLog
from server.teleop.records import CycleSample, HandInput, HoldRecord, WrittenCommand
from server.teleop.wrist_channel import ArmInput

logger = logging.getLogger(__name__)

CycleSink = Callable[[CycleSample], None]


class ControlCycle:
    """The cycle's state and counters; `run()` is called by the loop's threads."""

    def __init__(
        self,
        *,
        arm: ArmDriver | None,
        hand: HandDriver | None,
        arm_active: bool,
        hand_active: bool,
        limits: safety.SafetyLimits,
        arm_lead: float,
        history: int,
        controls: OperatorControls,
        latch: MotionLatch,
        latency: LatencyLog,
        clock: Callable[[], float],
    ) -> None:
        self.arm, self.hand = arm, hand
        self.arm_active, self.hand_active = arm_active, hand_active
        self.limits, self.controls, self.latch = limits, controls, latch
        self._clock = clock
        self.log = CommandLog(history, latency)
        self.holds: deque[HoldRecord] = deque(maxlen=history)
        self.hand_input: HandInput | None = None
        self.arm_input: ArmInput | None = None
        self.arm_q: tuple[float, ...] | None = None  # the latest measured joints (rad)
        self.wrist_observation: object | None = None  # the newest one (recorded, not used)
        self.sink: CycleSink | None = None  # set while recording (server/demos/)
        self._notes: CycleNotes | None = None
        self.state = safety.SafetyState()
        self._lock = threading.Lock()
        self._restart_arm = threading.Event()
        self._tripped: str | None = None  # the latch engaged since the last cycle: why
        self._trip_lock = threading.Lock()
        self.last_cycle = -math.inf
        self.moving = False
        self.hold_reason: str | None = "not started"
        self.hand_writer = (
            HandWriter(hand, clock, limits.max_input_age) if hand is not None else None
        )
        # Only a loop that drives the arm sends it points and stops it.
        self.arm_writer = (
            ArmWriter(
                arm,
                self.log.arm_written,
                self.driver_error,
                clock,
                max_input_age=limits.max_input_age,
                lead=arm_lead,
                on_restart=self._restart_arm.set,
            )
            if arm_active and arm is not None
            else None
        )
        self.cycles = 0

    def trip(self, reason: str) -> None:
        """The latch engaged (any thread): the next cycle holds for `reason`."""
        with self._trip_lock:
            self._tripped = reason

    def input_expiry(self) -> float:
        """When the oldest input of the active channels turns older than the watchdog age
        (monotonic s; -inf if a channel has no input yet)."""
        return self._input_stamp(self.hand_input, self.arm_input) + self.limits.max_input_age

    @property
    def commands(self) -> deque[WrittenCommand]:
        """The last `history` commands the drivers took (hand and arm)."""
        return self.log.commands

    @property
    def arm_commands(self) -> int:
        """Arm points the driver took."""
        return self.log.arm_commands

    @property
    def hand_commands(self) -> int:
        """Hand commands the driver took."""
        return self.hand_writer.stats.sent if self.hand_writer is not None else 0

    @property
    def stale_at_write(self) -> int:
        """Commands dropped because their input was too old when they reached the driver."""
        arm = self.arm_writer.stats.expired if self.arm_writer is not None else 0
        hand = self.hand_writer.stats.stale if self.hand_writer is not None else 0
        return arm + hand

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
        # A hand-only loop reads the arm too when the collision guard checks the fingers there.
        reads_arm = self.arm_active or self.limits.arm_guard is not None
        try:
            if reads_arm and self.arm is not None:
                arm_q = self.arm.read_state().positions
                self.arm_q = arm_q
            if self.hand_active and resuming and self.hand is not None:
                hand_p = self.hand.read_state().pulses  # a bus transaction: only when needed
        except DriverError as e:
            self.driver_error(f"state read failed: {e}")
        return arm_q, hand_p

    def run(self, trigger: str, timings: dict[str, float], input_stamp: float | None) -> None:
        """One cycle, triggered by "glove", "camera" or "watchdog"."""
        with self._lock:
            sink = self.sink
            if sink is None:
                self._run(trigger, timings, input_stamp)
                return
            self._notes = notes = CycleNotes()
            hand_in, arm_in = self.hand_input, self.arm_input
            try:
                self._run(trigger, timings, input_stamp)
            finally:
                self._notes = None
                hold = None if self.moving else self.hold_reason
                sink(notes.sample(self.last_cycle, trigger, hand_in, arm_in,
                                  self.wrist_observation, hold, timings))  # fmt: skip

    def _run(self, trigger: str, timings: dict[str, float], input_stamp: float | None) -> None:
        """The cycle itself (under `run`'s lock)."""
        # Inputs first, then the clock: an input stored by another thread meanwhile is then
        # never younger than `now` (which the safety layer would hold as from the future).
        hand_in, arm_in = self.hand_input, self.arm_input
        now = self._clock()
        self.last_cycle = now
        self.cycles += 1
        deadman = self.controls.deadman_held(now)
        latch = self.latch.state
        state = replace(self.state, estop_latched=latch.estop, fault=latch.fault)
        if self._restart_arm.is_set():  # the arm ran out of points: restart from rest
            self._restart_arm.clear()
            state = replace(state, last_arm_velocity=None)
        with self._trip_lock:
            tripped, self._tripped = self._tripped, None
        if tripped is not None:
            self.state = replace(state, last_time=None, last_arm_velocity=None,
                                  approaching=False)  # fmt: skip
            self._hold(tripped, now, self._input_stamp(hand_in, arm_in))
            return
        cycle_stamp = self._input_stamp(hand_in, arm_in)
        resuming = state.last_time is None
        # Reading the hand is a bus transaction (tens of ms, under this cycle's lock): only
        # for a cycle that may resume motion, and never for the watchdog's, whose job is to
        # hold on time (it does not resume motion: the next input cycle does).
        may_resume = (
            resuming
            and trigger != "watchdog"
            and deadman
            and not (latch.estop or latch.fault)
            and now - cycle_stamp <= self.limits.max_input_age
        )
        arm_measured, hand_measured = self._read_measured(may_resume)
        notes = self._notes
        if notes is not None:
            notes.arm_measured, notes.hand_measured = arm_measured, hand_measured
        resume_from = None
        if self.arm_writer is not None and state.last_arm_velocity is None:
            resume_from = self.arm_writer.resume_point()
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
        decision, new_state, _ = safety.step(state, inputs, now, self.limits)
        safety_s = time.perf_counter() - started
        if notes is not None:
            notes.stages["safety"] = safety_s
        if isinstance(decision, safety.Hold):
            self.state = new_state
            self._hold(decision.reason.value, now, cycle_stamp)
            return
        if resuming and not may_resume:
            return  # a watchdog cycle: motion resumes on the next input, from measurements
        self.state = new_state
        self.moving, self.hold_reason = True, None
        camera_stamp = arm_in.stamp if arm_in else None
        # The arm gets one point per wrist observation (camera cycles): a controller
        # consumes trajectory points at its own pace, and streaming every glove cycle would
        # queue them ahead of the operator. Glove cycles still pass the arm target through
        # the safety layer, so its limiter (and its clock, which times the points) runs on.
        if trigger == "camera" and decision.arm is not None and self.arm_writer is not None:
            if notes is not None:
                notes.arm_command = decision.arm
            self.arm_writer.submit(
                ArmSetpoint(
                    decision.arm,
                    now,
                    cycle_stamp,
                    self.state.motion_time,
                    self.state.motion_epoch,
                    self.state.motion_origin,
                    camera_stamp,
                    {**timings, "safety": safety_s},
                )
            )
        last_hand = self.hand_writer.last_sent if self.hand_writer is not None else None
        if decision.hand is not None and decision.hand != last_hand:
            self._write_hand(
                decision.hand,
                HandDecision(trigger, timings, input_stamp, safety_s, now, cycle_stamp,
                             hand_in.stamp if hand_in else None, camera_stamp),
            )  # fmt: skip

    def _write_hand(self, pulses: tuple[int, ...], decision: HandDecision) -> None:
        assert self.hand_writer is not None
        outcome = self.hand_writer.write(pulses, decision.cycle_stamp)
        if isinstance(outcome, HandWriteFailed):
            self.driver_error(f"hand command refused: {outcome.message}")
            self._hold("fault", decision.decided_at, decision.cycle_stamp)
            return
        if outcome is None:
            return
        notes = self._notes
        if notes is not None:
            notes.hand_command = pulses
            notes.stages["hand_write"] = outcome.write_s
            if decision.input_stamp is not None:
                stage = f"{decision.trigger}_to_hand"
                notes.stages[stage] = outcome.written_at - decision.input_stamp
        self.log.hand_written(outcome, pulses, decision)

    def driver_error(self, message: str) -> None:
        """A driver refused a command or failed (any thread): latched in the console's latch at
        once, which halts the drivers; every cycle then holds until the operator clears it."""
        logger.error("teleoperation: %s", message)
        self.latch.report_fault(message)

    def _hold(self, reason: str, now: float, input_stamp: float) -> None:
        if self.moving or reason != self.hold_reason:
            self.holds.append(HoldRecord(now, reason, input_stamp))
        if self.moving:
            self.stop_arm()
        self.moving, self.hold_reason = False, reason

    def stop_arm(self) -> None:
        if self.arm_writer is not None:
            self.arm_writer.halt()
