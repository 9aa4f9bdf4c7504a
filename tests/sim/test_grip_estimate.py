"""The grip a part needs and the grip the hand has (the figures a set without ATs reports)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from sim.grasp_validation import ValidationConfig
from sim.grip_estimate import (
    flexion_torques,
    grip_available_n,
    grip_figures,
    grip_needed_n,
    pair_friction,
)
from sim.hand_spec import FINGER_BY_NAME


def test_a_lift_against_its_weight_needs_twice_the_weight_over_twice_the_friction() -> None:
    # 2.4 kg lifted (+z) against 1x its weight, mu 0.25 on each of two sides.
    assert grip_needed_n(2.4, (0, 0, 1), 1.0, 0.25) == pytest.approx(2.4 * 9.81 * 2 / 0.5)
    # Sideways against 1x the weight: weight and resistance at right angles.
    assert grip_needed_n(0.32, (1, 0, 0), 1.0, 0.5) == pytest.approx(
        0.32 * 9.81 * math.sqrt(2) / 1.0
    )
    assert grip_needed_n(1.0, (0, 0, 2), 0.0, 0.5) == pytest.approx(9.81)  # direction normalised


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
    assert pair_friction(config) == pytest.approx(config.friction**2)  # Bullet's product
    assert set(flexion_torques(config).values()) == {config.joint_effort_limit_nm}
    tendon = SimpleNamespace(
        friction_pair=0.5,
        flexion_torque_nm={"index_flex1": 0.3, "index_flex2": 0.2, "thumb": 0.9},
        resistance_weights=1.0,
    )
    assert pair_friction(tendon) == 0.5
    torques = flexion_torques(tendon)
    assert torques["index"] == 0.2 and torques["thumb"] == 0.9 and torques["pinky"] == 0.0
    needed, available = grip_figures(tendon, 1.0, (0, 0, 1))
    assert needed == pytest.approx(2 * 9.81 / 1.0)
    assert available == pytest.approx(
        0.2 / sum(p.length for p in FINGER_BY_NAME["index"].phalanges)
    )
