"""The underactuated coupling of one flexion actuator to three joints."""

from __future__ import annotations

import pytest

from sim.finger_coupling import advance, free_flexion, max_budget_for_travel, stroke_of

LIMITS = (1.5, 1.7, 1.4)


def test_free_motion_is_proportional_to_joint_ranges() -> None:
    q = free_flexion(0.5, LIMITS)
    assert q == pytest.approx((0.75, 0.85, 0.7))
    assert stroke_of(q, LIMITS) == pytest.approx(0.5)


def test_advancing_free_finger_matches_free_flexion() -> None:
    q = (0.0, 0.0, 0.0)
    for _ in range(10):
        q = advance(q, -1, LIMITS, 0.1 * sum(LIMITS))
    assert q == pytest.approx(LIMITS)


def test_contact_on_proximal_stops_it_and_distal_joints_keep_curling() -> None:
    q0 = (0.4, 0.45, 0.37)
    q = advance(q0, 0, LIMITS, 0.6)
    assert q[0] == q0[0]  # blocked proximal joint holds
    assert q[1] > q0[1] and q[2] > q0[2]  # the rest of the stroke curls the distal joints
    assert sum(q) - sum(q0) == pytest.approx(0.6)  # tendon stroke is conserved


def test_joint_at_limit_passes_its_share_on() -> None:
    q = advance((1.5, 0.0, 0.0), -1, LIMITS, 1.0)
    assert q[0] == 1.5
    assert q[1] + q[2] == pytest.approx(1.0)


def test_distal_contact_stalls_the_finger() -> None:
    q0 = (0.3, 0.3, 0.3)
    assert advance(q0, 2, LIMITS, 1.0) == q0
    assert max_budget_for_travel(q0, 2, LIMITS, (0.09, 0.045, 0.02), 0.005) == 0.0


def test_step_budget_bounds_fingertip_travel() -> None:
    reach = (0.09, 0.045, 0.02)
    budget = max_budget_for_travel((0.0, 0.0, 0.0), -1, LIMITS, reach, 0.005)
    q = advance((0.0, 0.0, 0.0), -1, LIMITS, budget)
    assert sum(qj * r for qj, r in zip(q, reach, strict=False)) == pytest.approx(0.005)
