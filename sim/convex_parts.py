"""Convex decomposition of a component mesh, so that it can be a free (dynamic) body in PyBullet.

PyBullet simulates concave triangle meshes only as static bodies; a moving part is a compound of
convex pieces. A nearly convex mesh is its own convex hull; anything else goes through V-HACD
(built into PyBullet).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from sim.errors import SimError
from sim.physics_scene import MAX_COMPOUND_CHILDREN, pybullet, quiet_c_output

# A mesh whose convex hull is at most this much larger (by volume) than the mesh is convex enough.
CONVEX_ENOUGH = 1.02
VHACD_RESOLUTION = 200_000
VHACD_CONCAVITY = 0.0005

ConvexPiece = NDArray[np.float64]  # (V, 3) m, the vertices of one convex piece


def convex_pieces(vertices: NDArray[np.float64], faces: NDArray[np.int64]) -> list[ConvexPiece]:
    """Vertex sets (object frame, m) of convex pieces whose union approximates the mesh."""
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    hull = mesh.convex_hull
    if mesh.is_volume and hull.volume <= CONVEX_ENOUGH * abs(mesh.volume):
        return [np.asarray(hull.vertices, dtype=np.float64)]
    with tempfile.TemporaryDirectory() as folder:
        source, target = Path(folder, "in.obj"), Path(folder, "out.obj")
        mesh.export(source)
        with quiet_c_output():
            pybullet.vhacd(
                str(source),
                str(target),
                str(Path(folder, "vhacd.log")),
                resolution=VHACD_RESOLUTION,
                concavity=VHACD_CONCAVITY,
            )
        pieces = _obj_pieces(target.read_text()) if target.is_file() else []
    if not pieces:
        raise SimError("convex decomposition (V-HACD) produced no piece for this mesh")
    return at_most(pieces, MAX_COMPOUND_CHILDREN)


def at_most(pieces: list[ConvexPiece], count: int) -> list[ConvexPiece]:
    """The pieces merged down to `count` (PyBullet's compound shapes hold no more): the two
    with the nearest centroids become the convex hull of both, until few enough. The union
    only grows, so the part's surface is never lost."""
    pieces = list(pieces)
    while len(pieces) > count:
        centroids = np.array([piece.mean(axis=0) for piece in pieces])
        gaps = np.linalg.norm(centroids[:, None] - centroids[None], axis=-1)
        gaps[np.diag_indices(len(pieces))] = np.inf
        i, j = sorted(np.unravel_index(int(np.argmin(gaps)), gaps.shape))
        merged = np.vstack([pieces[i], pieces[j]])
        hull = trimesh.convex.convex_hull(merged)
        pieces[i] = np.asarray(hull.vertices, dtype=np.float64)
        del pieces[j]
    return pieces


def _obj_pieces(text: str) -> list[ConvexPiece]:
    """The vertices of each object ('o' block) of an OBJ file (face indices are global)."""
    vertices: list[list[float]] = []
    pieces: list[set[int]] = []
    for line in text.splitlines():
        head, _, rest = line.partition(" ")
        if head == "v":
            vertices.append([float(v) for v in rest.split()[:3]])
        elif head == "o" or (head == "f" and not pieces):
            pieces.append(set())
        if head == "f":
            pieces[-1].update(int(token.split("/")[0]) - 1 for token in rest.split())
    table = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
    return [table[sorted(piece)] for piece in pieces if len(piece) >= 4]
