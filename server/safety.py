"""Safety layer between operator input and the drivers: pure limit, rate, watchdog and latch logic.

`step(state, inputs, now) -> (Command | Hold, new_state, events)` decides, once per control
cycle, what may be sent to the arm and the hand. Rules, in order of precedence:

1. A non-finite or backwards `now` -> Hold (the clock cannot be trusted).
2. A driver fault latches (`state.fault`) and an e-stop press latches (`state.estop_latched`);
   while latched -> Hold. Re-arm (`inputs.rearm`) clears the e-stop latch and `inputs.clear_fault`
   clears the fault latch, each only while the e-stop is released, no new fault is reported and
   the deadman is released (so clearing never starts motion by itself).
3. Deadman not held -> Hold: motion only while the enable switch is held.
4. Watchdog: input older than `max_input_age` (or from the future, or non-finite) -> Hold. An
   old target is never replayed; after any Hold the rate limiters restart from rest.
5. Targets with NaN/inf or of the wrong length -> Hold (the whole command is rejected).
6. Arm joints (rad) are clamped into the SDA5F limits shrunk by `joint_margin`, then limited per
   cycle: |dq| <= max_joint_step, |dq/dt| <= velocity_scale * SDA5F velocity, and
   |d(dq/dt)/dt| <= max_joint_acceleration (with a braking cap so it stops at the target).
   Position limits win over the acceleration limit. Hand pulses are clamped into the actuator
   ranges of sim/hand_spec.py shrunk by `pulse_margin`, rounded, and rate-limited by
   `max_pulse_rate` (pulses/s).

Every clamp and hold is reported as a SafetyEvent with a reason, and counted in the state.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from dataclasses import replace as _replace

from drivers.arm.arm import JointLimits
from drivers.arm.sda5f_limits import SDA5F_LIMITS
from sim.hand_spec import ACTUATORS

logger = logging.getLogger(__name__)

PULSE_LIMITS: tuple[tuple[int, int], ...] = tuple((a.pulse_min, a.pulse_max) for a in ACTUATORS)
"""(min, max) pulses per actuator in eq. (3) order, from sim/hand_spec.py."""


class SafetyConfigError(ValueError):
    """SafetyLimits are malformed (non-finite, negative, wrong length)."""


class EventKind(enum.Enum):
    """Why the safety layer held or changed a command."""

    CLOCK = "clock"
    FAULT = "fault"
    ESTOP = "estop"
    DEADMAN = "deadman"
    STALE_INPUT = "stale_input"
    NON_FINITE = "non_finite"
    BAD_INPUT = "bad_input"
    NO_REFERENCE = "no_reference"
    JOINT_LIMIT = "joint_limit"
    STEP_LIMIT = "step_limit"
    VELOCITY_LIMIT = "velocity_limit"
    ACCELERATION_LIMIT = "acceleration_limit"
    PULSE_LIMIT = "pulse_limit"
    PULSE_RATE = "pulse_rate"
    REARMED = "rearmed"
    FAULT_CLEARED = "fault_cleared"


@dataclass(frozen=True)
class SafetyEvent:
    """One clamp, hold or latch change: its kind, a readable reason, the joint if any."""

    kind: EventKind
    reason: str
    joint: str | None = None


@dataclass(frozen=True)
class SafetyLimits:
    """Limits enforced by `step`. Angles in rad, times in s, pulses integer."""

    arm: JointLimits = SDA5F_LIMITS
    joint_margin: float = 0.02  # rad inside each position limit
    max_joint_step: float = 0.05  # rad per cycle
    velocity_scale: float = 0.5  # fraction of the arm's rated speed
    max_joint_acceleration: float = 4.0  # rad/s^2
    pulse_limits: tuple[tuple[int, int], ...] = PULSE_LIMITS
    pulse_margin: int = 0  # pulses inside each actuator range
    max_pulse_rate: float = 6000.0  # pulses/s
    max_input_age: float = 0.1  # s
    max_dt: float = 0.05  # s, longest cycle the rate limits integrate over
    nominal_dt: float = 1.0 / 60.0  # s, cycle assumed right after a hold

    def __post_init__(self) -> None:
        scalars = {
            "joint_margin": self.joint_margin,
            "max_joint_step": self.max_joint_step,
            "velocity_scale": self.velocity_scale,
            "max_joint_acceleration": self.max_joint_acceleration,
            "max_pulse_rate": self.max_pulse_rate,
            "max_input_age": self.max_input_age,
            "max_dt": self.max_dt,
            "nominal_dt": self.nominal_dt,
        }
        for name, value in scalars.items():
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise SafetyConfigError(f"SafetyLimits.{name} must be finite and > 0, got {value}")
        if not isinstance(self.pulse_margin, int) or self.pulse_margin < 0:
            raise SafetyConfigError(f"pulse_margin must be an int >= 0, got {self.pulse_margin!r}")
        if len(self.pulse_limits) != len(ACTUATORS):
            raise SafetyConfigError(f"pulse_limits needs {len(ACTUATORS)} (min, max) pairs")
        for (low, high), a in zip(self.pulse_limits, ACTUATORS, strict=True):
            if high - low <= 2 * self.pulse_margin:
                raise SafetyConfigError(f"{a.name}: pulse range {low}..{high} too narrow")
        for name, lo, hi in zip(self.arm.names, self.arm.lower, self.arm.upper, strict=True):
            if hi - lo <= 2 * self.joint_margin:
                raise SafetyConfigError(f"joint {name}: range too narrow for the margin")

    def joint_bounds(self) -> tuple[tuple[float, float], ...]:
        """Enforced (lower, upper) rad per joint: the arm limits shrunk by joint_margin."""
        m = self.joint_margin
        return tuple(
            (lo + m, hi - m) for lo, hi in zip(self.arm.lower, self.arm.upper, strict=True)
        )

    def pulse_bounds(self) -> tuple[tuple[int, int], ...]:
        """Enforced (min, max) pulses per actuator: the ranges shrunk by pulse_margin."""
        m = self.pulse_margin
        return tuple((lo + m, hi - m) for lo, hi in self.pulse_limits)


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
    """Count `events`; log a warning when a kind starts firing, debug while it keeps firing."""
    counts = dict(state.counts)
    for e in events:
        counts[e.kind.value] = counts.get(e.kind.value, 0) + 1
        log = logger.debug if e.kind.value in state.last_kinds else logger.warning
        log("safety: %s (%s)", e.reason, e.kind.value)
    kinds = tuple(sorted({e.kind.value for e in events}))
    return _replace(state, counts=tuple(sorted(counts.items())), last_kinds=kinds)


def _limit_arm(
    limits: SafetyLimits,
    target: tuple[float, ...],
    ref: tuple[float, ...],
    v_prev: tuple[float, ...],
    dt: float,
    events: list[SafetyEvent],
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    out, velocity = [], []
    for j, name in enumerate(limits.arm.names):
        lo, hi = limits.joint_bounds()[j]
        goal = min(max(target[j], lo), hi)
        if goal != target[j]:
            events.append(
                SafetyEvent(EventKind.JOINT_LIMIT, f"{name} target {target[j]:.4f} rad clamped "
                            f"to {goal:.4f} (accepted {lo:.4f}..{hi:.4f})", name)
            )  # fmt: skip
        v_max = limits.velocity_scale * limits.arm.velocity[j]
        a_max = limits.max_joint_acceleration
        error = goal - ref[j]
        v = error / dt if dt > 0 else 0.0
        step_cap = limits.max_joint_step / dt if dt > 0 else 0.0
        brake_cap = math.sqrt(2.0 * a_max * abs(error))  # still able to stop at the goal
        caps = ((v_max, EventKind.VELOCITY_LIMIT), (step_cap, EventKind.STEP_LIMIT))
        for cap, kind in caps:
            if abs(v) > cap:
                v = math.copysign(cap, v)
                events.append(SafetyEvent(kind, f"{name} {kind.value}: {cap:.3f} rad/s", name))
        v = math.copysign(min(abs(v), max(brake_cap, a_max * dt)), v)
        low_v, high_v = v_prev[j] - a_max * dt, v_prev[j] + a_max * dt
        if not low_v <= v <= high_v:
            v = min(max(v, low_v), high_v)
            v = min(max(v, -min(v_max, step_cap)), min(v_max, step_cap))
            events.append(
                SafetyEvent(EventKind.ACCELERATION_LIMIT, f"{name} acceleration limited", name)
            )
        q = min(max(ref[j] + v * dt, lo), hi)  # position limits win
        out.append(q)
        velocity.append((q - ref[j]) / dt if dt > 0 else 0.0)
    return tuple(out), tuple(velocity)


def _limit_hand(
    limits: SafetyLimits,
    target: tuple[float, ...],
    ref: tuple[int, ...],
    dt: float,
    events: list[SafetyEvent],
) -> tuple[int, ...]:
    out = []
    max_step = int(math.floor(limits.max_pulse_rate * dt))
    for i, a in enumerate(ACTUATORS):
        lo, hi = limits.pulse_bounds()[i]
        goal = int(round(min(max(target[i], lo), hi)))
        if not lo <= target[i] <= hi:
            events.append(
                SafetyEvent(EventKind.PULSE_LIMIT, f"{a.name} target {target[i]:.0f} pulses "
                            f"clamped to {goal} (accepted {lo}..{hi})", a.name)
            )  # fmt: skip
        start = min(max(ref[i], lo), hi)
        delta = goal - start
        if abs(delta) > max_step:
            delta = max_step if delta > 0 else -max_step
            events.append(
                SafetyEvent(EventKind.PULSE_RATE, f"{a.name} limited to {max_step} pulses", a.name)
            )
        out.append(int(start + delta))
    return tuple(out)


def step(
    state: SafetyState, inputs: SafetyInputs, now: float, limits: SafetyLimits | None = None
) -> tuple[Command | Hold, SafetyState, tuple[SafetyEvent, ...]]:
    """One safety cycle at `now` (s, monotonic): the command or Hold, new state, events."""
    limits = limits or SafetyLimits()
    events: list[SafetyEvent] = []

    def hold(kind: EventKind, reason: str, st: SafetyState) -> tuple[Hold, SafetyState, tuple]:
        events.append(SafetyEvent(kind, reason))
        st = _replace(st, last_time=None, last_arm_velocity=None)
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
    }
    for name, value in checked.items():
        if isinstance(value, str):
            kind = EventKind.NON_FINITE if "finite" in value else EventKind.BAD_INPUT
            return hold(kind, f"{name} rejected: {value}", state)
    arm_target, hand_target = checked["arm_target"], checked["hand_target"]
    resuming = state.last_time is None
    arm_ref = checked["arm_measured"] if resuming else None
    arm_ref = arm_ref or state.last_arm or checked["arm_measured"]
    hand_ref = checked["hand_measured"] if resuming else None
    hand_ref = hand_ref or state.last_hand or checked["hand_measured"]
    if arm_target is not None and arm_ref is None:
        return hold(EventKind.NO_REFERENCE, "arm target without a measured arm position", state)
    if hand_target is not None and hand_ref is None:
        return hold(EventKind.NO_REFERENCE, "hand target without measured hand pulses", state)
    if arm_ref is not None and arm_target is not None:
        bounds = limits.joint_bounds()
        if not all(lo <= q <= hi for q, (lo, hi) in zip(arm_ref, bounds, strict=True)):
            return hold(EventKind.JOINT_LIMIT, "measured arm outside the enforced limits", state)

    dt = limits.nominal_dt if resuming else min(now - state.last_time, limits.max_dt)
    arm_cmd, velocity = None, state.last_arm_velocity
    if arm_target is not None:
        v_prev = state.last_arm_velocity or (0.0,) * n_arm
        arm_cmd, velocity = _limit_arm(limits, arm_target, arm_ref, v_prev, dt, events)
    hand_cmd = None
    if hand_target is not None:
        ref = tuple(int(round(p)) for p in hand_ref)  # type: ignore[union-attr]
        hand_cmd = _limit_hand(limits, hand_target, ref, dt, events)
    state = _replace(
        state,
        last_arm=arm_cmd or state.last_arm,
        last_arm_velocity=velocity if arm_cmd is not None else None,
        last_hand=hand_cmd or state.last_hand,
        last_time=now,
        last_stamp=stamp,
    )
    return Command(arm_cmd, hand_cmd), _counted(state, events), tuple(events)
