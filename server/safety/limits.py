"""What the safety layer enforces: its limits (SafetyLimits) and the events it reports."""

from __future__ import annotations

import enum
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from server.errors import ServerError
from sim.arm_limits import SDA5F_LIMITS, JointLimits
from sim.hand_spec import ACTUATORS

# The cell's collision guard: (arm joints rad, hand pulses or None) -> None, or what touches what.
WorkspaceGuard = Callable[[tuple[float, ...], Sequence[float] | None], str | None]

PULSE_LIMITS: tuple[tuple[int, int], ...] = tuple((a.pulse_min, a.pulse_max) for a in ACTUATORS)
"""(min, max) pulses per actuator in eq. (3) order, from sim/hand_spec.py."""


class SafetyConfigError(ServerError, ValueError):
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
    CONTINUITY = "continuity"
    WORKSPACE = "workspace"  # an arm or hand link would enter the housing or the floor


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
    # Continuity guard: when the arm starts following (start, re-arm, clutch re-engage, any
    # hold) and its target is farther than this from where it starts (rad, on any joint), it
    # approaches at `approach_velocity` (rad/s per joint) until it is within that distance.
    continuity_distance: float = 0.1
    approach_velocity: float = 0.25
    # rad: how far outside the enforced limits a measured arm may rest and still be started
    # from (clamped to the limit): a joint stopped at a clamped limit reads back a float32
    reference_tolerance: float = 1e-3
    # The cell's collision model (sim/arm_guard.py): (arm joints rad, hand pulses or None) ->
    # None when clear, else what would touch what; commands it names are held (WORKSPACE).
    arm_guard: WorkspaceGuard | None = field(default=None, compare=False, repr=False)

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
            "continuity_distance": self.continuity_distance,
            "approach_velocity": self.approach_velocity,
            "reference_tolerance": self.reference_tolerance,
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
