"""Appliance registration: the appliance's pose in the cell world from touched or typed points.

Each point pairs a feature of the appliance model p_i (appliance frame, e.g. a casing corner)
with where it was found in the cell world w_i: touched with the pointer tip on the palm (its
world position from the arm's joint angles by FK, `pointer_tip_in_world`) or typed. The
rigid least-squares fit w_i ~ R p_i + t (mapping/point_fit.py, no scale) is world_T_appliance;
the residuals |w_i - (R p_i + t)| say how well the points agree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.arm_kinematics import ArmKinematics
from mapping.errors import MappingError
from mapping.point_fit import as_points, fit_points
from sim.transforms import Matrix4, se3

MIN_POINTS = 3
MIN_SPREAD = 0.02  # m, RMS spread of the points across their best-fit line
POINTER_TIP_IN_PALM = (0.0, 0.15, 0.0)
"""Default pointer tip (m) in the palm frame: a pointer held 150 mm out along the fingers."""


class RegistrationError(MappingError, ValueError):
    """Registration points are too few, not finite, mismatched or do not span a plane."""


@dataclass(frozen=True, eq=False)
class ApplianceRegistration:
    """A fitted appliance pose.

    `world_T_appliance` (4x4, m); `appliance_points` and `world_points` (N, 3) m, the pairs
    it was fitted from; `residuals` (N,) m per pair.
    """

    world_T_appliance: Matrix4
    appliance_points: NDArray[np.float64]
    world_points: NDArray[np.float64]
    residuals: NDArray[np.float64]

    @property
    def rms(self) -> float:
        """RMS residual (m)."""
        return float(np.sqrt(np.mean(self.residuals**2)))

    @property
    def max_residual(self) -> float:
        """Largest residual (m)."""
        return float(self.residuals.max())

    def summary(self) -> str:
        """One line: point count and residuals in mm."""
        return (
            f"{len(self.residuals)} points, residual RMS {self.rms * 1e3:.2f} mm, "
            f"max {self.max_residual * 1e3:.2f} mm"
        )


def register_appliance(
    appliance_points: ArrayLike, world_points: ArrayLike, min_spread: float = MIN_SPREAD
) -> ApplianceRegistration:
    """Fit world_T_appliance from N >= 3 pairs (N, 3) m that span a plane.

    Raises RegistrationError for too few, mismatched, non-finite or collinear points.
    """
    fit = fit_points(
        appliance_points,
        world_points,
        with_scale=False,
        min_spread=min_spread,
        names=("appliance_points", "world_points"),
        hint=f"touch at least {MIN_POINTS} points that span a plane (e.g. three casing corners)",
        error=RegistrationError,
    )
    return ApplianceRegistration(
        world_T_appliance=se3(fit.rotation, fit.translation),
        appliance_points=as_points(appliance_points, "appliance_points", RegistrationError),
        world_points=as_points(world_points, "world_points", RegistrationError),
        residuals=fit.residuals,
    )


def pointer_tip_in_world(
    world_T_base: ArrayLike,
    kinematics: ArmKinematics,
    arm_q: ArrayLike,
    tip_in_tool: ArrayLike = POINTER_TIP_IN_PALM,
) -> NDArray[np.float64]:
    """World position (3,) m of a pointer tip given in the tool frame of `kinematics` (the
    palm, for a palm kinematics) at joint angles `arm_q` (7,) rad; `world_T_base` 4x4 places
    the arm base (torso link)."""
    tip = np.asarray(tip_in_tool, dtype=np.float64)
    if tip.shape != (3,) or not np.all(np.isfinite(tip)):
        raise RegistrationError(f"pointer tip must be 3 finite numbers (m), got {tip.tolist()}")
    pose = np.asarray(world_T_base, dtype=np.float64) @ kinematics.base_T_tool(arm_q)
    return pose[:3, :3] @ tip + pose[:3, 3]


__all__ = [
    "MIN_POINTS",
    "POINTER_TIP_IN_PALM",
    "ApplianceRegistration",
    "RegistrationError",
    "pointer_tip_in_world",
    "register_appliance",
]
