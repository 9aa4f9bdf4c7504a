"""The grip a part needs and the grip the hand has (the figures a set without ATs reports)."""

from __future__ import annotations

import math

import pytest

from sim.grip_estimate import (
    flexion_torques,
    grip_available_n,
    grip_figures,
    grip_needed_n,
    pair_friction,
)
from sim.hand_spec import FINGER_BY_NAME, FINGERS
from sim.validation_types import ValidationConfig


def test_a_lift_against_its_weight_needs_twice_the_weight_over_twice_the_friction() -> None:
    # 2.4 kg lifted (+z) against 1x its weight, mu 0.25 on each of two sides.
    assert grip_needed_n(2.4, (0, 0, 1), 1.0, 0.25) == pytest.approx(2.4 * 9.81 * 2 / 0.5)
    # Sideways against 1x the weight: weight and resistance at right angles.
    assert grip_needed_n(0.32, (1, 0, 0), 1.0, 0.5) == pytest.approx(
        0.32 * 9.81 * math.sqrt(2) / 1.0
    )
    assert grip_needed_n(1.0, (0, 0, 2), 0.0, 0.5) == pytest.approx(9.81)  # direction normalised


def test_a_fixtures_retention_adds_to_what_the_grip_must_carry() -> None:
    # B: 0.18 kg pulled up (+z) against 1x its weight out of clips that break out at 12 N.
    weight = 0.18 * 9.81
    assert grip_needed_n(0.18, (0, 0, 1), 1.0, 0.5, 12.0) == pytest.approx(2 * weight + 12.0)
    # Sideways out of a 3 N sleeve: the sleeve adds along the pull, the weight stays at right
    # angles to it.
    assert grip_needed_n(0.32, (1, 0, 0), 1.0, 0.5, 3.0) == pytest.approx(
        math.hypot(0.32 * 9.81 + 3.0, 0.32 * 9.81)
    )


def test_the_hand_has_its_four_fingertips_at_the_rated_torque() -> None:
    lengths = {
        n: sum(p.length for p in FINGER_BY_NAME[n].phalanges)
        for n in ("index", "middle", "ring", "pinky")
    }
    torques = dict.fromkeys((*lengths, "thumb"), 2.0)
    assert grip_available_n(torques) == pytest.approx(sum(2.0 / v for v in lengths.values()))
    torques["thumb"] = 100.0  # the thumb is not counted: the palm takes the fingers' reaction
    assert grip_available_n(torques) == pytest.approx(sum(2.0 / v for v in lengths.values()))


def test_the_configs_torque_and_friction_pair_are_read_as_declared() -> None:
    config = ValidationConfig()
    assert pair_friction(config) == config.friction  # the hand's links are 1.0: the part's value
    rated = config.drive.flexion.joint_torque_nm
    torques = flexion_torques(config)
    assert rated > 0 and set(torques) == {f.name for f in FINGERS}
    assert all(t == pytest.approx(rated) for t in torques.values())
    needed, available = grip_figures(config, 1.0, (0, 0, 1))
    assert needed == pytest.approx(2 * 9.81 / (2 * config.friction))  # weight + 1 weight pull-out
    assert available == pytest.approx(grip_available_n(flexion_torques(config)))
    clipped, _ = grip_figures(config, 1.0, (0, 0, 1), retention_n=12.0)
    assert clipped == pytest.approx((2 * 9.81 + 12.0) / (2 * config.friction))
