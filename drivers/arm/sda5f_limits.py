"""YASKAWA Motoman SDA5F per-arm joint limits (S, L, E, U, R, B, T), approximations to verify.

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

from drivers.arm.arm import JointLimits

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
