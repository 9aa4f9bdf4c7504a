"""Least-squares rigid or similarity fit of paired 3-D points (Umeyama), shared by the workspace
calibration and the appliance registration.

With source points c_i and target points b_i, the fit b_i ~ s R c_i + t comes from the SVD
U D V^T of the cross-covariance (1/N) sum (b_i - b_mean)(c_i - c_mean)^T:
R = U diag(1, 1, det(U V^T)) V^T, s = tr(D diag(1, 1, det(U V^T))) / var(c) (or s = 1 for a
rigid fit), t = b_mean - s R c_mean. Residuals are |b_i - (s R c_i + t)| (m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray


@dataclass(frozen=True, eq=False)
class PointFit:
    """b ~ scale * rotation @ c + translation; `residuals` (N,) m per pair."""

    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    scale: float
    residuals: NDArray[np.float64]


def as_points(values: ArrayLike, what: str, error: type[Exception]) -> NDArray[np.float64]:
    """`values` as a finite (N, 3) float64 array (m); raises `error` naming `what` otherwise."""
    try:
        points = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise error(f"{what} must be an (N, 3) array of numbers (m)") from e
    if points.ndim != 2 or points.shape[1] != 3:
        raise error(f"{what} must have shape (N, 3), got {points.shape}")
    bad = ~np.all(np.isfinite(points), axis=1)
    if bad.any():
        raise error(f"{what}: pair {int(np.argmax(bad))} is not finite (NaN or inf)")
    return points


def check_spread(
    centred: NDArray[np.float64], what: str, min_spread: float, hint: str, error: type[Exception]
) -> None:
    """Raise `error` unless the centred points (N, 3) spread `min_spread` m off their best line."""
    spread = np.linalg.svd(centred / math.sqrt(len(centred)), compute_uv=False)
    if spread[1] < min_spread:
        raise error(
            f"{what} are collinear or coincident (spread {spread[1] * 1e3:.1f} mm across their "
            f"line; at least {min_spread * 1e3:.1f} mm needed): {hint}"
        )


def fit_points(
    source: ArrayLike,
    target: ArrayLike,
    *,
    with_scale: bool,
    min_spread: float,
    names: tuple[str, str],
    hint: str,
    error: type[Exception],
) -> PointFit:
    """Umeyama fit of target ~ s R source + t from N >= 3 pairs (N, 3) m.

    `names` name the two point sets in errors; `error` is the caller's exception class, raised
    for mismatched, non-finite, too few or collinear points.
    """
    labels = [name.replace("_", " ") for name in names]
    c = as_points(source, names[0], error)
    b = as_points(target, names[1], error)
    if len(c) != len(b):
        raise error(f"{len(c)} {labels[0]} but {len(b)} {labels[1]} (pairs needed)")
    if len(c) < 3:
        raise error(f"a fit needs at least 3 pairs, got {len(c)}")
    c_mean, b_mean = c.mean(axis=0), b.mean(axis=0)
    cc, bc = c - c_mean, b - b_mean
    check_spread(cc, names[0], min_spread, hint, error)
    check_spread(bc, names[1], min_spread, hint, error)
    u, d, vt = np.linalg.svd(bc.T @ cc / len(c))
    sign = np.ones(3)
    sign[2] = np.sign(np.linalg.det(u @ vt)) or 1.0
    rotation = (u * sign) @ vt
    scale = float(d @ sign / np.mean(np.sum(cc * cc, axis=1))) if with_scale else 1.0
    translation = b_mean - scale * rotation @ c_mean
    residuals = np.linalg.norm(b - (scale * c @ rotation.T + translation), axis=1)
    return PointFit(rotation, translation, scale, residuals)


__all__ = ["PointFit", "as_points", "check_spread", "fit_points"]
