"""Grasp quality of section III-B: the caging test of eq. (1) and d_h of eq. (2)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import linprog
from scipy.spatial import ConvexHull, QhullError

# Points whose spread along their thinnest principal direction is below this share of their
# spread along the widest are coplanar: a slab 0.1 mm thick on a 10 cm hand encloses nothing.
COPLANAR_RELATIVE_TOLERANCE = 1e-3
# ... and below this absolute spread (m) whatever their size (numerical noise).
COPLANAR_TOLERANCE = 1e-9
# Equality tolerance of the feasibility problem (m): a COM on the hull boundary counts as inside.
FEASIBILITY_TOLERANCE = 1e-9


def is_degenerate(points: ArrayLike) -> bool:
    """True if the points (N, 3) m span no volume: fewer than 4, or all (nearly) coplanar."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if len(pts) < 4 or not np.all(np.isfinite(pts)):
        return True
    singular_values = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
    # Singular value / sqrt(N) is the RMS spread along a principal direction; the smallest is
    # the spread off the best-fit plane.
    thinnest, widest = singular_values[-1], singular_values[0]
    return bool(
        thinnest / np.sqrt(len(pts)) < COPLANAR_TOLERANCE
        or thinnest < COPLANAR_RELATIVE_TOLERANCE * widest
    )


def cages(points: ArrayLike, com: ArrayLike) -> bool:
    """Eq. (1): is the COM g (3,) a convex combination of the points p_i (N, 3)?

    Decided as the feasibility problem  sum_i a_i p_i = g,  a_i >= 0,  sum_i a_i = 1  (a linear
    program with zero objective, HiGHS). Degenerate point sets (fewer than 4 points, coplanar)
    enclose no volume and are not caging.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    g = np.asarray(com, dtype=np.float64).reshape(3)
    if is_degenerate(pts) or not np.all(np.isfinite(g)):
        return False
    if np.any(g < pts.min(axis=0)) or np.any(g > pts.max(axis=0)):
        return False  # outside the points' bounding box, hence outside their hull: infeasible
    # Centre and scale for conditioning; the problem is invariant to this affine change.
    center = pts.mean(axis=0)
    scale = float(np.max(np.abs(pts - center))) or 1.0
    a_eq = np.vstack([((pts - center) / scale).T, np.ones(len(pts))])
    b_eq = np.concatenate([(g - center) / scale, [1.0]])
    result = linprog(
        c=np.zeros(len(pts)),
        A_eq=a_eq,
        b_eq=b_eq,
        bounds=(0.0, None),
        method="highs",
        options={"primal_feasibility_tolerance": FEASIBILITY_TOLERANCE},
    )
    return bool(result.status == 0)


def hull_vertex_centroid(points: ArrayLike) -> NDArray[np.float64]:
    """c of eq. (2): the mean (3,) of the vertices of Hull(P) (not of all points)."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if is_degenerate(pts):
        raise ValueError(f"{len(pts)} points span no volume: their hull has no vertices to average")
    try:
        hull = ConvexHull(pts)
    except QhullError as e:
        raise ValueError(f"Qhull could not build the hull of {len(pts)} points: {e}") from e
    centroid: NDArray[np.float64] = pts[hull.vertices].mean(axis=0)
    return centroid


def hull_com_distance(points: ArrayLike, com: ArrayLike) -> float:
    """d_h of eq. (2): || c - g || in m, c the centroid of the hull vertices."""
    return float(np.linalg.norm(hull_vertex_centroid(points) - np.asarray(com, dtype=np.float64)))
