"""The free part as PyBullet needs it: its inertia about a given COM and its convex pieces as
files."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray


def inertia_about_com(
    vertices: NDArray[np.float64], faces: NDArray[np.int64], mass: float, com: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Principal moments (3,) kg m^2 and principal axes (3, 3; columns, object frame) of a solid
    of uniform density and total `mass` kg, about the point `com` (m)."""
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    volume = abs(float(mesh.volume))
    if not mesh.is_volume or volume <= 0.0:
        extent = np.ptp(np.asarray(vertices), axis=0)  # fall back on the bounding box
        moments = mass * (np.sum(extent**2) - extent**2) / 12.0
        return np.maximum(moments, 1e-9), np.eye(3)
    tensor = np.asarray(mesh.moment_inertia) * (mass / volume)
    offset = np.asarray(com, dtype=np.float64) - np.asarray(mesh.center_mass)
    tensor = tensor + mass * (float(offset @ offset) * np.eye(3) - np.outer(offset, offset))
    moments, axes = np.linalg.eigh(tensor)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    return np.maximum(moments, 1e-9), axes


def write_pieces(pieces: Sequence[NDArray[np.float64]], folder: Path) -> list[str]:
    """Each convex piece as an OBJ file of its hull (PyBullet builds a compound from files)."""
    files = []
    for k, piece in enumerate(pieces):
        hull = trimesh.convex.convex_hull(piece)
        path = folder / f"piece{k}.obj"
        path.write_text(
            "".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in hull.vertices)
            + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in hull.faces)
        )
        files.append(str(path))
    return files
