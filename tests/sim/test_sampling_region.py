"""The sampling region weighs palm positions by surface area, not by how many spins fit."""

from __future__ import annotations

import numpy as np

from sim.sampling_region import RegionConfig, assemble_region, sample_palm_pose


def _region_with_uneven_spins():
    """Point 0 (normal +x) is free at all 12 spins, point 1 (normal +z) at one only."""
    points = np.array([[0.05, 0.0, 0.0], [0.0, 0.0, 0.05]])
    normals = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    width = 2.0 * np.pi / 12
    sectors = [(0, (s + 0.5) * width) for s in range(12)] + [(1, 0.5 * width)]
    return assemble_region(points, normals, sectors, RegionConfig(spin_sectors=12))


def test_each_free_point_weighs_the_same_whatever_its_free_spins() -> None:
    region = _region_with_uneven_spins()
    assert len(region) == 13
    weights = np.diff(np.concatenate([[0.0], region.cumulative]))
    assert np.isclose(region.cumulative[-1], 1.0)
    by_point = {
        tuple(n): float(weights[np.all(region.normals == n, axis=1)].sum())
        for n in np.unique(region.normals, axis=0)
    }
    assert np.isclose(by_point[(1.0, 0.0, 0.0)], 0.5)
    assert np.isclose(by_point[(0.0, 0.0, 1.0)], 0.5)


def test_uniform_draws_land_on_both_points_about_equally() -> None:
    region = _region_with_uneven_spins()
    com = np.zeros(3)
    on_top = sum(
        sample_palm_pose(region, com, seed=3, index=i, palm_gap=0.0, wrap_bias=0.0).object_T_palm[
            2, 2
        ]
        < -0.5  # palm z = -normal: the palm faces down onto point 1
        for i in range(2000)
    )
    assert 850 < on_top < 1150  # 1 in 13 if every (point, spin) pair weighed the same


def test_an_empty_region_has_no_weights() -> None:
    region = assemble_region(np.zeros((3, 3)), np.tile([0.0, 0.0, 1.0], (3, 1)), [], RegionConfig())
    assert len(region) == 0 and region.cumulative.shape == (0,)
