"""Caging test of eq. (1) and d_h of eq. (2) on constructed point sets."""

from __future__ import annotations

import numpy as np
import pytest

from sim.grasp_quality import cages, hull_com_distance, hull_vertex_centroid, is_degenerate

CUBE = np.array([[x, y, z] for x in (0.0, 0.1) for y in (0.0, 0.1) for z in (0.0, 0.1)])


def test_com_inside_cube_cages() -> None:
    assert cages(CUBE, [0.05, 0.05, 0.05])


def test_com_outside_cube_does_not_cage() -> None:
    assert not cages(CUBE, [0.15, 0.05, 0.05])
    assert not cages(CUBE, [0.1 + 1e-5, 0.05, 0.05])


@pytest.mark.parametrize("com", [[0.1, 0.05, 0.05], [0.0, 0.0, 0.0], [0.05, 0.05, 0.1]])
def test_com_on_boundary_cages(com: list[float]) -> None:
    # alpha >= 0 in eq. (1) admits the boundary: a face, an edge or a vertex.
    assert cages(CUBE, com)


def test_tetrahedron_inside_and_outside() -> None:
    tetra = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    assert cages(tetra, [0.2, 0.2, 0.2])
    assert not cages(tetra, [0.4, 0.4, 0.4])  # beyond the slanted face x + y + z = 1


@pytest.mark.parametrize(
    "points",
    [
        np.zeros((0, 3)),
        CUBE[:3],  # fewer than 4 points
        np.array(
            [[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 0]], dtype=float
        ),  # coplanar
        np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]], dtype=float),  # collinear
    ],
)
def test_degenerate_point_sets_do_not_cage(points: np.ndarray) -> None:
    assert is_degenerate(points)
    # Even a COM lying in the plane of the points is not caged: no volume is enclosed.
    assert not cages(points, points.mean(axis=0) if len(points) else [0, 0, 0])


def test_d_h_uses_hull_vertices_not_all_points() -> None:
    # Interior points must not shift the centroid: c is the mean of the 8 cube vertices.
    points = np.vstack([CUBE, [[0.01, 0.01, 0.01], [0.02, 0.02, 0.02]]])
    np.testing.assert_allclose(hull_vertex_centroid(points), [0.05, 0.05, 0.05], atol=1e-12)
    # g = (0.05, 0.05, 0.08): d_h = |(0, 0, -0.03)| = 0.03 m.
    assert hull_com_distance(points, [0.05, 0.05, 0.08]) == pytest.approx(0.03, abs=1e-12)


def test_d_h_hand_computed_tetrahedron() -> None:
    tetra = np.array([[0, 0, 0], [0.04, 0, 0], [0, 0.04, 0], [0, 0, 0.04]], dtype=float)
    # c = (0.01, 0.01, 0.01); g = (0.01, 0.01, 0.0) -> d_h = 0.01.
    assert hull_com_distance(tetra, [0.01, 0.01, 0.0]) == pytest.approx(0.01)


def test_d_h_of_degenerate_set_raises() -> None:
    with pytest.raises(ValueError, match="span no volume"):
        hull_vertex_centroid(CUBE[:3])


def test_coplanarity_is_relative_to_the_hull_size() -> None:
    # A 5 µm-thick sliver of a 10 cm square: no volume to enclose a COM, whatever its spread.
    sliver = np.array([[x, y, z] for x in (0.0, 0.1) for y in (0.0, 0.1) for z in (0.0, 5e-6)])
    assert is_degenerate(sliver)
    assert not cages(sliver, [0.05, 0.05, 2.5e-6])
    # The same thickness ratio is degenerate at any scale; a 1 cm-thick slab of it is not.
    assert is_degenerate(sliver * 1000.0)
    slab = sliver * np.array([1.0, 1.0, 2000.0])
    assert not is_degenerate(slab) and cages(slab, [0.05, 0.05, 0.005])
