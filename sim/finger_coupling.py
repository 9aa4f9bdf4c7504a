"""Underactuated coupling of one flexion actuator to the three joints of its finger.

Model (a tendon with equal moment arms and preloaded return springs, as in adaptive hands):
the actuator stroke s = pulse / pulse_max sets the total flexion budget
`sum(q) = s * sum(q_max)`. In free motion the budget is shared in proportion to each joint's
range (q_j = s * q_max_j). When phalanx j touches something, joints 1..j stop (the contact blocks
every joint that moves that phalanx) and the rest of the stroke goes to the distal joints, which
keep curling; a joint at its limit passes its share on too. The finger stalls when no joint can
move. The pulse that reproduces a grasp is therefore `pulse_max * sum(q) / sum(q_max)`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def free_flexion(stroke: float, limits: FloatArray) -> FloatArray:
    """Joint angles (3,) rad of an unobstructed finger at stroke in [0, 1]."""
    return np.clip(stroke, 0.0, 1.0) * np.asarray(limits, dtype=np.float64)


def stroke_of(q: FloatArray, limits: FloatArray) -> float:
    """Stroke in [0, 1] that the joint angles (3,) rad of a finger correspond to."""
    return float(np.sum(q) / np.sum(limits))


def active_joints(q: FloatArray, locked_through: int, limits: FloatArray, eps: float = 1e-9) -> NDArray[np.bool_]:
    """Mask (3,) of joints that can still flex: distal to the last blocked phalanx and below limit.

    `locked_through` = index of the most distal phalanx in contact (-1 if none).
    """
    mask = np.arange(3) > locked_through
    return mask & (np.asarray(q) < np.asarray(limits) - eps)


def advance(q: FloatArray, locked_through: int, limits: FloatArray, budget: float) -> FloatArray:
    """Joint angles (3,) after adding `budget` rad of tendon stroke to the free joints.

    The budget is shared among the active joints in proportion to their ranges; a joint that
    reaches its limit passes the rest of its share on (so the sum grows by `budget` unless the
    finger stalls).
    """
    q = np.array(q, dtype=np.float64)
    limits = np.asarray(limits, dtype=np.float64)
    remaining = float(budget)
    for _ in range(3):
        active = active_joints(q, locked_through, limits)
        if remaining <= 1e-12 or not active.any():
            break
        share = np.where(active, limits, 0.0)
        step = remaining * share / share.sum()
        new_q = np.minimum(q + step, limits)
        remaining -= float(np.sum(new_q - q))
        q = new_q
    return q


def max_budget_for_travel(
    q: FloatArray, locked_through: int, limits: FloatArray, reach: FloatArray, max_travel: float
) -> float:
    """Largest budget (rad) whose step moves no point of the finger more than `max_travel` m.

    `reach[j]` is the distance (m) from joint j to the fingertip; a joint turning by dq moves
    points distal to it by at most reach[j] * dq.
    """
    active = active_joints(q, locked_through, limits)
    if not active.any():
        return 0.0
    share = np.where(active, limits, 0.0)
    travel_per_budget = float(np.sum(share * np.asarray(reach)) / share.sum())
    return max_travel / travel_per_budget
