"""Normalisation, colours, quality levels and diversity of the representative AT set."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from sim.at_selection import are_distinct, d_h_color, normalize_d_h, quality_level, select_diverse
from sim.grasp_trial_types import GraspTrialResult
from sim.transforms import se3


def test_normalisation_ends_and_constant_set() -> None:
    np.testing.assert_allclose(normalize_d_h([0.02, 0.03, 0.06]), [0.0, 0.25, 1.0])
    np.testing.assert_allclose(normalize_d_h([0.02, 0.02]), [0.0, 0.0])


def test_colour_ends_are_red_and_blue_and_gradient_is_smooth() -> None:
    assert d_h_color(0.0) == (1.0, 0.0, 0.0)
    assert d_h_color(1.0) == (0.0, 0.0, 1.0)
    colours = np.array([d_h_color(t) for t in np.linspace(0, 1, 101)])
    assert np.max(np.abs(np.diff(colours, axis=0))) < 0.07  # no jumps between neighbours


def test_quality_levels() -> None:
    assert [quality_level(t) for t in (0.0, 0.32, 0.34, 0.66, 0.67, 1.0)] == [
        "High",
        "High",
        "Medium",
        "Medium",
        "Low",
        "Low",
    ]


def _result(
    index: int, position: tuple[float, float, float], yaw_deg: float, d_h: float
) -> GraspTrialResult:
    pose = se3(Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix(), position)
    return GraspTrialResult(
        index,
        pose,
        (1000,) * 5 + (700, 700),
        np.zeros(17),
        ("palm",),
        (),
        np.zeros((4, 3)),
        True,
        d_h,
        0.0,
    )


def test_distinct_means_one_centimetre_or_fifteen_degrees() -> None:
    a = se3(None, [0, 0, 0])
    assert not are_distinct(a, se3(None, [0.009, 0, 0]))
    assert are_distinct(a, se3(None, [0.011, 0, 0]))
    assert are_distinct(a, se3(Rotation.from_euler("x", 16, degrees=True).as_matrix(), [0, 0, 0]))


def test_select_diverse_starts_at_best_and_keeps_only_distinct_poses() -> None:
    results = [
        _result(i, (0.002 * i, 0.0, 0.0), 0.0, 0.01 + 0.001 * i) for i in range(20)
    ]  # 2 mm apart
    results.append(_result(99, (0.05, 0.0, 0.0), 0.0, 0.05))
    chosen = select_diverse(results, keep=10)
    assert chosen[0].index == 0  # smallest d_h first
    poses = [c.object_T_palm for c in chosen]
    assert all(are_distinct(poses[i], poses[j]) for i in range(len(poses)) for j in range(i))
    assert 99 in [c.index for c in chosen]  # the farthest grasp is picked
    assert len(chosen) < 10  # the near-duplicates cannot all be kept
    assert math.isclose(min(c.d_h for c in chosen), 0.01)


def test_select_diverse_is_deterministic_under_input_order() -> None:
    results = [
        _result(i, (0.03 * (i % 5), 0.01 * i, 0.0), 7.0 * i, 0.02 + 0.0005 * ((i * 7) % 11))
        for i in range(30)
    ]
    forward = [r.index for r in select_diverse(results, 12)]
    backward = [r.index for r in select_diverse(list(reversed(results)), 12)]
    assert forward == backward
