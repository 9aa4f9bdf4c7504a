"""Underactuated coupling of one flexion actuator to the three joints of its finger.

Model (a tendon with equal moment arms and preloaded return springs, as in adaptive hands):
the actuator stroke s = pulse / pulse_max sets the total flexion budget
`sum(q) = s * sum(q_max)`. In free motion the budget is shared in proportion to each joint's
range (q_j = s * q_max_j). When phalanx j touches something, joints 1..j stop (the contact blocks
every joint that moves that phalanx) and the rest of the stroke goes to the distal joints, which
keep curling; a joint at its limit passes its share on too. The finger stalls when no joint can
move. The pulse that reproduces a grasp is therefore `pulse_max * sum(q) / sum(q_max)`.

Plain floats on 3-tuples: these run in the inner loop of every grasp trial.
"""

from __future__ import annotations

from collections.abc import Sequence

Joints = tuple[float, float, float]
_EPS = 1e-9


def free_flexion(stroke: float, limits: Sequence[float]) -> Joints:
    """Joint angles (rad) of an unobstructed finger at stroke in [0, 1]."""
    s = min(max(stroke, 0.0), 1.0)
    return (s * limits[0], s * limits[1], s * limits[2])


def stroke_of(q: Sequence[float], limits: Sequence[float]) -> float:
    """Stroke in [0, 1] that the joint angles (rad) of a finger correspond to."""
    return sum(q) / sum(limits)


def active_joints(
    q: Sequence[float], locked_through: int, limits: Sequence[float]
) -> tuple[bool, bool, bool]:
    """Joints that can still flex: distal to the last blocked phalanx and below their limit.

    `locked_through` = index of the most distal phalanx in contact (-1 if none).
    """
    return tuple(j > locked_through and q[j] < limits[j] - _EPS for j in range(3))  # type: ignore[return-value]


def advance(
    q: Sequence[float], locked_through: int, limits: Sequence[float], budget: float
) -> Joints:
    """Joint angles after adding `budget` rad of tendon stroke to the free joints.

    The budget is shared among the active joints in proportion to their ranges; a joint that
    reaches its limit passes the rest of its share on (so the sum grows by `budget` unless the
    finger stalls).
    """
    new = [float(q[0]), float(q[1]), float(q[2])]
    remaining = budget
    for _ in range(3):
        active = active_joints(new, locked_through, limits)
        share = sum(limits[j] for j in range(3) if active[j])
        if remaining <= 1e-12 or share == 0.0:
            break
        round_budget = remaining
        for j in range(3):
            if active[j]:
                moved = min(new[j] + round_budget * limits[j] / share, limits[j]) - new[j]
                new[j] += moved
                remaining -= moved
    return (new[0], new[1], new[2])


def max_budget_for_travel(
    q: Sequence[float],
    locked_through: int,
    limits: Sequence[float],
    reach: Sequence[float],
    max_travel: float,
) -> float:
    """Largest budget (rad) whose step moves no point of the finger more than `max_travel` m.

    `reach[j]` is the distance (m) from joint j to the farthest point of the finger; a joint
    turning by dq moves points distal to it by at most reach[j] * dq.
    """
    active = active_joints(q, locked_through, limits)
    share = sum(limits[j] for j in range(3) if active[j])
    if share == 0.0:
        return 0.0
    travel_per_budget = sum(limits[j] * reach[j] for j in range(3) if active[j]) / share
    return max_travel / travel_per_budget
