"""Choosing a diverse set of representative ATs, normalising d_h, colours and quality levels."""

from __future__ import annotations

import colorsys
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.grasp_trial_types import GraspTrialResult
from sim.hand_spec import ACTUATORS
from sim.transforms import rotation_angle_between

DISTINCT_POSITION_M = 0.01
DISTINCT_ANGLE_RAD = math.radians(15.0)
QUALITY_LEVELS = ("High", "Medium", "Low")


def pose_distance(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[float, float]:
    """(position distance in m, rotation angle in rad) between two palm poses (4x4)."""
    return float(np.linalg.norm(a[:3, 3] - b[:3, 3])), rotation_angle_between(a, b)


def are_distinct(a: NDArray[np.float64], b: NDArray[np.float64]) -> bool:
    """Two palm poses are distinct unless they are within 1 cm AND within 15 degrees."""
    distance, angle = pose_distance(a, b)
    return distance >= DISTINCT_POSITION_M or angle >= DISTINCT_ANGLE_RAD


def _aperture(result: GraspTrialResult) -> NDArray[np.float64]:
    """The 7 pulses scaled to [0, 1] (finger aperture and thumb placement)."""
    spans = np.array([a.pulse_max - a.pulse_min for a in ACTUATORS], dtype=np.float64)
    return np.asarray(result.actuation, dtype=np.float64) / spans


def _approach_angle(a: GraspTrialResult, b: GraspTrialResult) -> float:
    cosine = float(np.clip(a.object_T_palm[:3, 2] @ b.object_T_palm[:3, 2], -1.0, 1.0))
    return math.acos(cosine)


def _spread(a: GraspTrialResult, b: GraspTrialResult) -> float:
    """Diversity metric: approach direction (palm normal) angle / 15 deg, palm position / 1 cm and
    aperture difference / 0.25, combined as a Euclidean norm."""
    distance, _ = pose_distance(a.object_T_palm, b.object_T_palm)
    approach = _approach_angle(a, b) / DISTINCT_ANGLE_RAD
    aperture = float(np.linalg.norm(_aperture(a) - _aperture(b))) / 0.25
    return math.sqrt((distance / DISTINCT_POSITION_M) ** 2 + approach**2 + aperture**2)


def _by_d_h(result: GraspTrialResult) -> tuple[float, int]:
    return (result.d_h, result.index)


def select_diverse(
    caging: Sequence[GraspTrialResult],
    keep: int,
    key: Callable[[GraspTrialResult], Any] = _by_d_h,
    second_approach_rad: float | None = None,
) -> list[GraspTrialResult]:
    """Farthest-point selection of up to `keep` pairwise-distinct caging grasps.

    Starts from the best by `key` (default: the smallest d_h); with `second_approach_rad`, the
    second pick is the best whose approach direction (palm normal) is at least that far from the
    first's, if there is one, so the set spans two approaches. Then repeatedly adds the
    candidate farthest (in `_spread`) from everything chosen so far, among those distinct
    (are_distinct) from all chosen; ties go to the better by `key`, so the choice is
    deterministic.
    """
    candidates = sorted(caging, key=key)
    if not candidates or keep <= 0:
        return []
    chosen = [candidates[0]]
    if second_approach_rad is not None and keep > 1:
        other = next(
            (c for c in candidates[1:] if _approach_angle(c, chosen[0]) >= second_approach_rad),
            None,
        )
        if other is not None:
            chosen.append(other)
    nearest = [min(_spread(c, pick) for pick in chosen) for c in candidates]
    allowed = [
        all(are_distinct(c.object_T_palm, pick.object_T_palm) for pick in chosen)
        for c in candidates
    ]
    while len(chosen) < keep:
        best = -1
        for i in range(len(candidates)):
            if allowed[i] and (best < 0 or nearest[i] > nearest[best]):
                best = i
        if best < 0:
            break
        pick = candidates[best]
        chosen.append(pick)
        for i, candidate in enumerate(candidates):
            if allowed[i]:
                allowed[i] = are_distinct(candidate.object_T_palm, pick.object_T_palm)
                nearest[i] = min(nearest[i], _spread(candidate, pick))
    return chosen


def normalize_d_h(d_h: ArrayLike) -> NDArray[np.float64]:
    """(d_h - min) / (max - min) over the set; all zeros when the set has no spread."""
    values = np.asarray(d_h, dtype=np.float64)
    if len(values) == 0:
        return values
    span = float(values.max() - values.min())
    return (values - values.min()) / span if span > 0 else np.zeros_like(values)


def d_h_color(normalized: float) -> tuple[float, float, float]:
    """RGB in [0, 1], a hue sweep: red (0, best) via yellow, green and cyan to blue (1, worst)."""
    t = min(max(float(normalized), 0.0), 1.0)
    r, g, b = colorsys.hsv_to_rgb((2.0 / 3.0) * t, 1.0, 1.0)
    return (round(r, 6), round(g, 6), round(b, 6))


def quality_level(normalized: float) -> str:
    """High for normalised d_h < 1/3, Medium below 2/3, Low above (the paper's Table I levels)."""
    if normalized < 1.0 / 3.0:
        return "High"
    if normalized < 2.0 / 3.0:
        return "Medium"
    return "Low"
