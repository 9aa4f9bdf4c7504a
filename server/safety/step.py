"""Safety layer between operator input and the drivers: pure limit, rate, watchdog and latch logic.

`step(state, inputs, now) -> (Command | Hold, new_state, events)` decides, once per control
cycle, what may be sent to the arm and the hand. Rules, in order of precedence:

1. A non-finite or backwards `now` -> Hold (the clock cannot be trusted).
2. A driver fault latches (`state.fault`) and an e-stop press latches (`state.estop_latched`);
   while latched -> Hold. Re-arm (`inputs.rearm`) clears the e-stop latch and `inputs.clear_fault`
   clears the fault latch, each only while the e-stop is released, no new fault is reported and
   the deadman is released (so clearing never starts motion by itself). The console keeps its
   own latch (server/safety/latch.py) and mirrors it into the state every cycle.
3. Deadman not held -> Hold: motion only while the enable switch is held.
4. Watchdog: input older than `max_input_age` (or from the future, or non-finite) -> Hold. An
   old target is never replayed; after any Hold the rate limiters restart from rest.
5. Targets with NaN/inf or of the wrong length -> Hold (the whole command is rejected).
6. Arm joints (rad) are clamped into the SDA5F limits shrunk by `joint_margin`, then limited per
   cycle: |dq| <= max_joint_step, |dq/dt| <= velocity_scale * SDA5F velocity, and
   |d(dq/dt)/dt| <= max_joint_acceleration (with a braking cap so it stops at the target).
   Position limits win over the acceleration limit. A reference (measured or resting arm)
   more than `reference_tolerance` outside the enforced limits -> Hold; closer, it is
   clamped to them (a joint resting at a clamped limit). Hand pulses are clamped into the actuator
   ranges of sim/hand_spec.py shrunk by `pulse_margin`, rounded, and rate-limited by
   `max_pulse_rate` (pulses/s).
7. Continuity: when the arm starts following (after any Hold, or after cycles without an arm
   target: start, re-arm, clutch re-engage) it starts from rest at `arm_resume_from` (where
   the arm rests: the last point it was sent) or the measured joints; a target farther than
   `continuity_distance` from there is approached at `approach_velocity` until within it.
8. Workspace (`limits.arm_guard`, the cell's collision model): each arm command, with the
   hand at this cycle's pulses or where it is, and each new hand command, with the arm where it
   was last sent or measured, is checked against the housing and the floor; a contact -> Hold
   (the arm and the hand both), and so is a hand command with no arm position to check it at.

The arm limiter steps only on cycles with `arm_step` (the loop: one per camera frame, the
points it sends), over the time since its previous step; other cycles check the arm's inputs
and hold like any cycle but leave its command where it is. The state carries the limiter's own
clock (`motion_time`, the time it integrated since the arm started following, `motion_epoch`
counting those starts, `motion_origin` where each began), so a streamer can time trajectory
points exactly as the limiter spaced them: one point per step, executed as limited.
Every clamp and hold is reported as a SafetyEvent with a reason, and counted in the state.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from dataclasses import replace as _replace

from server.core.log_aggregation import AggregatedWarnings
from server.safety.limiters import ArmMotion, clamped, limit_arm, limit_hand, start_motion
from server.safety.limits import (
    PULSE_LIMITS,
    EventKind,
    SafetyConfigError,
    SafetyEvent,
    SafetyLimits,
)
from server.safety.workspace_rule import workspace_refusal
from sim.hand_spec import ACTUATORS

logger = logging.getLogger(__name__)
_warnings = AggregatedWarnings(logger)

__all__ = [
    "PULSE_LIMITS",
    "Command",
    "EventKind",
    "Hold",
    "SafetyConfigError",
    "SafetyEvent",
    "SafetyInputs",
    "SafetyLimits",
    "SafetyState",
    "input_fresh",
    "step",
]


@dataclass(frozen=True)
class SafetyInputs:
    """What one cycle sees. Arm targets/measurements in rad, hand in pulses, stamp in s."""

    arm_target: Sequence[float] | None = None
    hand_target: Sequence[float] | None = None
    input_stamp: float = -math.inf  # time.monotonic() of the operator input the targets come from
    deadman: bool = False
    estop: bool = False
    rearm: bool = False
    driver_fault: str | None = None
    clear_fault: bool = False
    arm_measured: Sequence[float] | None = None
    hand_measured: Sequence[float] | None = None
    arm_resume_from: Sequence[float] | None = None  # rad, where the arm rests if it is not at
    # its measured joints yet (the last point of a trajectory still playing)
    arm_step: bool = True  # integrate the arm limiter this cycle (False: check, do not move)


@dataclass(frozen=True)
class Command:
    """What may be sent now: arm joint targets (rad) and hand pulses (eq. 3), each optional."""

    arm: tuple[float, ...] | None
    hand: tuple[int, ...] | None


@dataclass(frozen=True)
class Hold:
    """Send nothing new: the drivers keep (or bring to) their current position."""

    reason: EventKind


@dataclass(frozen=True)
class SafetyState:
    """Latches, the last emitted command and per-kind event counts (kind value -> count)."""

    estop_latched: bool = False
    fault: str | None = None
    last_arm: tuple[float, ...] | None = None
    last_arm_velocity: tuple[float, ...] | None = None  # rad/s, None = at rest
    last_hand: tuple[int, ...] | None = None
    last_time: float | None = None  # None after a hold: limiters restart from rest
    last_stamp: float = -math.inf
    counts: tuple[tuple[str, int], ...] = field(default=())
    last_kinds: tuple[str, ...] = ()  # event kinds of the previous cycle (for edge-logging)
    approaching: bool = False  # continuity guard active: slow approach to a far target
    motion_time: float = 0.0  # s the arm limiter integrated since the arm started following
    motion_epoch: int = 0  # how many times the arm started following
    motion_origin: tuple[float, ...] | None = None  # rad, where the current epoch started
    last_arm_time: float | None = None  # when the arm limiter last stepped

    def count(self, kind: EventKind) -> int:
        """How many events of `kind` were emitted so far."""
        return dict(self.counts).get(kind.value, 0)


def input_fresh(stamp: float, now: float, max_age: float = 0.1) -> bool:
    """True iff `stamp`, `now` (s, one monotonic clock) are finite and 0 <= now - stamp <= max_age.

    Anything else (NaN/inf, a stamp from the future, an old stamp) is stale: hold, never replay.
    """
    try:
        stamp, now, max_age = float(stamp), float(now), float(max_age)
    except (TypeError, ValueError):
        return False
    finite = math.isfinite(stamp) and math.isfinite(now) and math.isfinite(max_age)
    return finite and 0.0 <= now - stamp <= max_age


def _finite_vector(values: Sequence[float] | None, n: int) -> tuple[float, ...] | str | None:
    """A tuple of n finite floats, None if values is None, or a reason string."""
    if values is None:
        return None
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        return "not numbers"
    if len(out) != n:
        return f"{len(out)} values, expected {n}"
    if not all(math.isfinite(v) for v in out):
        return "not finite (NaN/inf rejected)"
    return out


def _counted(state: SafetyState, events: list[SafetyEvent]) -> SafetyState:
    """Count `events`; a warning when a kind starts firing (at most one line per kind per
    second, with the count of the others), debug while it keeps firing."""
    counts = dict(state.counts)
    for e in events:
        counts[e.kind.value] = counts.get(e.kind.value, 0) + 1
        message = f"safety: {e.reason} ({e.kind.value})"
        if e.kind.value in state.last_kinds:
            logger.debug("%s", message)
        else:
            _warnings.warn(e.kind.value, message)
    kinds = tuple(sorted({e.kind.value for e in events}))
    return _replace(state, counts=tuple(sorted(counts.items())), last_kinds=kinds)


def step(
    state: SafetyState, inputs: SafetyInputs, now: float, limits: SafetyLimits | None = None
) -> tuple[Command | Hold, SafetyState, tuple[SafetyEvent, ...]]:
    """One safety cycle at `now` (s, monotonic): the command or Hold, new state, events."""
    limits = limits or SafetyLimits()
    events: list[SafetyEvent] = []

    def hold(kind: EventKind, reason: str, st: SafetyState) -> tuple[Hold, SafetyState, tuple]:
        events.append(SafetyEvent(kind, reason))
        st = _replace(st, last_time=None, last_arm_velocity=None, approaching=False)
        return Hold(kind), _counted(st, events), tuple(events)

    try:
        now = float(now)
    except (TypeError, ValueError):
        now = math.nan
    if not math.isfinite(now) or (state.last_time is not None and now < state.last_time):
        return hold(EventKind.CLOCK, f"clock value {now!r} is not finite or went back", state)

    fault, estop_latched = state.fault, state.estop_latched
    if inputs.driver_fault:
        fault = str(inputs.driver_fault)
    if inputs.estop:
        estop_latched = True
    quiet = not inputs.deadman and not inputs.estop and not inputs.driver_fault
    if estop_latched and inputs.rearm and quiet:
        estop_latched = False
        events.append(SafetyEvent(EventKind.REARMED, "e-stop re-armed"))
    if fault is not None and inputs.clear_fault and quiet:
        events.append(SafetyEvent(EventKind.FAULT_CLEARED, f"driver fault cleared: {fault}"))
        fault = None
    state = _replace(state, fault=fault, estop_latched=estop_latched)
    if fault is not None:
        return hold(EventKind.FAULT, f"driver fault latched: {fault}", state)
    if estop_latched:
        return hold(EventKind.ESTOP, "e-stop latched (release it, then re-arm)", state)
    if not inputs.deadman:
        return hold(EventKind.DEADMAN, "deadman not held", state)
    stamp = inputs.input_stamp
    if not input_fresh(stamp, now, limits.max_input_age) or stamp < state.last_stamp:
        return hold(EventKind.STALE_INPUT, f"input stamp {stamp!r} stale at {now:.3f} s", state)

    n_arm, n_hand = limits.arm.joint_count, len(ACTUATORS)
    checked = {
        "arm_target": _finite_vector(inputs.arm_target, n_arm),
        "hand_target": _finite_vector(inputs.hand_target, n_hand),
        "arm_measured": _finite_vector(inputs.arm_measured, n_arm),
        "hand_measured": _finite_vector(inputs.hand_measured, n_hand),
        "arm_resume_from": _finite_vector(inputs.arm_resume_from, n_arm),
    }
    for name, value in checked.items():
        if isinstance(value, str):
            kind = EventKind.NON_FINITE if "finite" in value else EventKind.BAD_INPUT
            return hold(kind, f"{name} rejected: {value}", state)
    arm_target, hand_target = checked["arm_target"], checked["hand_target"]
    resuming = state.last_time is None
    arm_starting = resuming or state.last_arm_velocity is None
    if arm_starting:
        arm_ref = checked["arm_resume_from"] or checked["arm_measured"] or state.last_arm
    else:
        arm_ref = state.last_arm
    hand_ref = checked["hand_measured"] if resuming else None
    hand_ref = hand_ref or state.last_hand or checked["hand_measured"]
    if arm_target is not None and arm_ref is None:
        return hold(EventKind.NO_REFERENCE, "arm target without a measured arm position", state)
    if hand_target is not None and hand_ref is None:
        return hold(EventKind.NO_REFERENCE, "hand target without measured hand pulses", state)
    if arm_ref is not None and arm_target is not None:
        # A reference a hair outside the enforced limits (a joint resting at a clamped limit,
        # read back through the controller's float32) starts from the limit; farther -> Hold.
        tol = limits.reference_tolerance
        bounds = limits.joint_bounds()
        if not all(lo - tol <= q <= hi + tol for q, (lo, hi) in zip(arm_ref, bounds, strict=True)):
            return hold(EventKind.JOINT_LIMIT, "measured arm outside the enforced limits", state)
        arm_ref = clamped(limits, arm_ref)

    dt = limits.nominal_dt if resuming else min(now - state.last_time, limits.max_dt)
    arm_cmd, velocity, motion = None, state.last_arm_velocity, ArmMotion.of(state)
    last_arm_time = state.last_arm_time
    if arm_target is not None and inputs.arm_step:
        assert arm_ref is not None
        if arm_starting:
            motion = start_motion(limits, state.motion_epoch, arm_target, arm_ref, events)
            arm_dt = limits.nominal_dt
            v_prev = (0.0,) * n_arm
        else:
            arm_dt = min(max(now - (state.last_arm_time or now), 0.0), limits.max_dt)
            v_prev = state.last_arm_velocity
        if arm_dt > 0.0:
            cap = limits.approach_velocity if motion.approaching else None
            arm_cmd, velocity = limit_arm(limits, arm_target, arm_ref, v_prev, arm_dt, events,
                                          cap)  # fmt: skip
            motion = motion.advanced(limits, arm_target, arm_cmd, arm_dt)
            last_arm_time = now
    if arm_target is None:
        velocity = None  # nothing to follow: the next target starts from rest
    hand_cmd = None
    if hand_target is not None:
        ref = tuple(int(round(p)) for p in hand_ref)  # type: ignore[union-attr]
        hand_cmd = limit_hand(limits, hand_target, ref, dt, events)
    new_hand = hand_cmd is not None and hand_cmd != state.last_hand
    if limits.arm_guard is not None and (arm_cmd is not None or new_hand):
        refused = workspace_refusal(limits.arm_guard, arm_cmd, hand_cmd, state.last_arm,
                                    checked["arm_measured"], hand_ref)  # fmt: skip
        if refused is not None:
            return hold(refused[0], refused[1], state)
    state = _replace(
        state,
        last_arm=arm_cmd or state.last_arm,
        last_arm_velocity=velocity,
        last_hand=hand_cmd or state.last_hand,
        last_time=now,
        last_stamp=stamp,
        approaching=motion.approaching if velocity is not None else False,
        motion_time=motion.time,
        motion_epoch=motion.epoch,
        motion_origin=motion.origin,
        last_arm_time=last_arm_time,
    )
    return Command(arm_cmd, hand_cmd), _counted(state, events), tuple(events)
