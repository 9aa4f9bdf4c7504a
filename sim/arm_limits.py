"""Joint limits of an arm (JointLimits) and the YASKAWA Motoman SDA5F's per-arm figures (S, L, E,
U, R, B, T), approximations to verify. The arm's description lives in sim/ with the hand's
(sim/hand_spec.py) and the kinematic chain (sim/arm_chain.py); drivers/ import it from here.

Two public sources disagree in places, so the enforced limits are their joint-by-joint
intersection (the tighter bound wins):

1. Datasheet figures (Yaskawa SDA5F catalogue, as commonly quoted; not checked against a
   specific revision): S ±170°, L ±110°, E ±170°, U ±135°, R ±170°, B ±110°, T ±180°;
   maximum speed 200°/s for S, L, E, U, 230°/s for R, B and 350°/s for T.
2. ros-industrial/motoman `motoman_sda5f_support/urdf/arm_macro.xacro`: S -1.57..4.71,
   L ±1.90, E ±2.95, U -1.57..2.00, R ±3.13, B ±1.90, T ±3.13 rad; velocity 3.48 rad/s for
   S..R, 4.00 for B, 6.10 for T.

These are APPROXIMATIONS. The controller's soft limits (S1CxG parameters, pulse limits per
axis) and its maximum speeds are the authority: read them on the real controller and
override these values in the driver config before relying on them. The bounds here are a
client-side guard only; the controller keeps its own limits.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, in the arm's wire order.

    `lower`/`upper`: position limits in rad; `velocity`: maximum speed in rad/s (> 0);
    `names`: joint names (e.g. "S", "L", ...), used in error messages.
    """

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.names)
        for field in ("lower", "upper", "velocity"):
            values = tuple(float(v) for v in getattr(self, field))
            if len(values) != n:
                raise ValueError(f"JointLimits.{field} has {len(values)} values, expected {n}")
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"JointLimits.{field} must be finite, got {values}")
            object.__setattr__(self, field, values)
        for name, lo, hi, v in zip(self.names, self.lower, self.upper, self.velocity, strict=True):
            if not lo < hi:
                raise ValueError(f"joint {name}: lower limit {lo} rad is not below upper {hi} rad")
            if not v > 0.0:
                raise ValueError(f"joint {name}: velocity limit {v} rad/s must be > 0")

    @property
    def joint_count(self) -> int:
        """Number of joints."""
        return len(self.names)

    def intersect(self, other: JointLimits) -> JointLimits:
        """The tighter of two limit sets, joint by joint (names from `self`)."""
        if other.joint_count != self.joint_count:
            raise ValueError(f"cannot intersect {self.joint_count} and {other.joint_count} joints")
        return JointLimits(
            names=self.names,
            lower=tuple(max(a, b) for a, b in zip(self.lower, other.lower, strict=True)),
            upper=tuple(min(a, b) for a, b in zip(self.upper, other.upper, strict=True)),
            velocity=tuple(min(a, b) for a, b in zip(self.velocity, other.velocity, strict=True)),
        )

    def min_duration(self, start: Sequence[float], end: Sequence[float]) -> float:
        """Shortest time in s to go from `start` to `end` (rad) with no joint over its limit."""
        return max(
            (abs(b - a) / v for a, b, v in zip(start, end, self.velocity, strict=True)),
            default=0.0,
        )


SDA5F_JOINT_NAMES: tuple[str, ...] = ("S", "L", "E", "U", "R", "B", "T")

_DATASHEET_RANGE_DEG = (170.0, 110.0, 170.0, 135.0, 170.0, 110.0, 180.0)
_DATASHEET_SPEED_DEG_S = (200.0, 200.0, 200.0, 200.0, 230.0, 230.0, 350.0)

SDA5F_DATASHEET_LIMITS = JointLimits(
    names=SDA5F_JOINT_NAMES,
    lower=tuple(-math.radians(d) for d in _DATASHEET_RANGE_DEG),
    upper=tuple(math.radians(d) for d in _DATASHEET_RANGE_DEG),
    velocity=tuple(math.radians(d) for d in _DATASHEET_SPEED_DEG_S),
)
"""Source 1 (datasheet figures), rad and rad/s."""

SDA5F_URDF_LIMITS = JointLimits(
    names=SDA5F_JOINT_NAMES,
    lower=(-1.57, -1.90, -2.95, -1.57, -3.13, -1.90, -3.13),
    upper=(4.71, 1.90, 2.95, 2.00, 3.13, 1.90, 3.13),
    velocity=(3.48, 3.48, 3.48, 3.48, 3.48, 4.00, 6.10),
)
"""Source 2 (ros-industrial URDF), rad and rad/s."""

SDA5F_LIMITS: JointLimits = SDA5F_DATASHEET_LIMITS.intersect(SDA5F_URDF_LIMITS)
"""Enforced by default: the tighter of both sources per joint (rad, rad/s)."""
