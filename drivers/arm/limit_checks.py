"""The arm drivers' checks of a command against the arm's joint limits (sim/arm_limits.py)."""

from __future__ import annotations

import math
from collections.abc import Sequence

from drivers.errors import DriverError
from sim.arm_limits import JointLimits


def check_positions(limits: JointLimits, positions: Sequence[float], what: str = "target") -> None:
    """Raise DriverError unless `positions` (rad) are finite, one per joint, within limits."""
    if len(positions) != limits.joint_count:
        raise DriverError(
            f"{what} has {len(positions)} joint positions, expected {limits.joint_count} "
            f"({', '.join(limits.names)})"
        )
    bad = []
    for name, q, lo, hi in zip(limits.names, positions, limits.lower, limits.upper, strict=True):
        if not math.isfinite(q):
            bad.append(f"{name}={q} (not finite)")
        elif not lo <= q <= hi:
            bad.append(f"{name}={q:.4f} rad (accepted {lo:.4f}..{hi:.4f})")
    if bad:
        raise DriverError(f"{what} refused: {'; '.join(bad)}")


def check_velocities(
    limits: JointLimits, velocities: Sequence[float], what: str = "segment"
) -> None:
    """Raise DriverError unless every |velocity| (rad/s) is finite and within its limit."""
    bad = []
    for name, v, vmax in zip(limits.names, velocities, limits.velocity, strict=True):
        if not math.isfinite(v) or abs(v) > vmax:
            bad.append(f"{name}={v:.4f} rad/s (limit {vmax:.4f})")
    if bad:
        raise DriverError(f"{what} too fast: {'; '.join(bad)}")
