"""The hand's per-link display shapes (the URDF's visual boxes, rounded) and its batched forward
kinematics (palm_T_link). Collision geometry stays the URDF's boxes (sim/)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import ArrayLike, NDArray

from operator_ui.urdf_model import LinkVisual, UrdfModel
from sim.hand_spec import ALL_JOINT_NAMES

EDGE_ROUNDING = 0.35
"""Radius of the palm's rounded edges, as a fraction of each half-extent."""
PHALANX_ROUNDING = 0.85
"""The phalanges' rounding: nearly round in section with domed ends, so the fingers read as
fingers rather than boxes (the same 108 triangles per link)."""
PALM_LINK = "palm"


def _unit_rounded_box(rounding: float) -> trimesh.Trimesh:
    """A cube spanning [-1, 1]^3 with rounded edges and corners, faces outward: on each face a
    3 x 3 grid whose middle quad is flat and whose outer quads bend over the edges (one row at
    45 degrees along each edge, one vertex on each corner's diagonal), 108 triangles. Vertices
    are on the cube's faces or on spheres of radius `rounding` around its inner corners."""
    inner = 1.0 - rounding
    grid = (-1.0, -inner, inner, 1.0)
    points, faces = [], []
    for axis in range(3):
        a, b = (axis + 1) % 3, (axis + 2) % 3  # (a, b, axis) right-handed
        for sign in (-1.0, 1.0):
            base = len(points)
            for u in grid:
                for v in grid:
                    point = np.zeros(3)
                    point[[axis, a, b]] = sign, u, v
                    points.append(point)
            for i in range(3):
                for j in range(3):
                    q = base + 4 * i + j
                    quad = (q, q + 4, q + 5, q + 1) if sign > 0 else (q, q + 1, q + 5, q + 4)
                    faces += [(quad[0], quad[1], quad[2]), (quad[0], quad[2], quad[3])]
    cube = np.array(points)
    core = np.clip(cube, -inner, inner)
    offset = cube - core
    shaped = core + rounding * offset / np.linalg.norm(offset, axis=1, keepdims=True)
    return trimesh.Trimesh(shaped, faces, process=True)  # merges the faces' shared vertices


_UNIT_SHAPES = {r: _unit_rounded_box(r) for r in (EDGE_ROUNDING, PHALANX_ROUNDING)}


def rounded(visual: LinkVisual, rounding: float = EDGE_ROUNDING) -> LinkVisual:
    """The visual's shape as a rounded box filling the same axis-aligned bounds (link frame, m),
    so phalanges and palm read as a hand while keeping their extents. Few triangles: software
    WebGL pays for every one, in every frame, for every ghost."""
    unit = _UNIT_SHAPES.get(rounding) or _unit_rounded_box(rounding)
    low, high = visual.vertices.min(axis=0), visual.vertices.max(axis=0)
    vertices = (low + high) / 2 + np.asarray(unit.vertices) * (high - low) / 2
    faces = np.asarray(unit.faces, dtype=np.uint32)
    return replace(visual, vertices=vertices.astype(np.float32), faces=faces)


class HandGeometry:
    """The hand URDF as display shapes: one rounded mesh per link with a visual box (`rounded`:
    the palm a slab with rounded edges, each phalanx nearly a capsule), in the link frame.

    `link_names` are the links with a shape (palm first, then the phalanges), the order of the
    second axis of `palm_T_links`; `joint_names` are `sim.hand_spec.ALL_JOINT_NAMES`.
    """

    def __init__(self, urdf_path: str | Path | None = None) -> None:
        if urdf_path is None:
            from assets import asset_path

            urdf_path = asset_path("hand", "dhand5st.urdf")
        self.model = UrdfModel.from_file(urdf_path)
        if set(self.model.joint_names) != set(ALL_JOINT_NAMES):
            raise ValueError(
                f"hand URDF {urdf_path} has joints {self.model.joint_names}, "
                f"expected {ALL_JOINT_NAMES}"
            )
        self.joint_names: tuple[str, ...] = ALL_JOINT_NAMES
        self._columns = [self.model.joint_names.index(n) for n in ALL_JOINT_NAMES]
        self.visuals: tuple[LinkVisual, ...] = tuple(
            rounded(v, EDGE_ROUNDING if v.link == PALM_LINK else PHALANX_ROUNDING)
            for v in self.model.visuals
        )
        self.link_names: tuple[str, ...] = tuple(v.link for v in self.visuals)
        self._rows = [self.model.link_index[n] for n in self.link_names]

    def joint_vector(self, joint_positions: Mapping[str, float]) -> NDArray[np.float64]:
        """Joint angles (17,) rad in `joint_names` order from a name -> angle mapping."""
        return np.array([float(joint_positions[n]) for n in self.joint_names])

    def palm_T_links(self, joint_values: ArrayLike) -> NDArray[np.float64]:
        """palm_T_link (N, len(link_names), 4, 4) for joint angles (N, 17) rad (`joint_names`).

        A (17,) input gives (len(link_names), 4, 4).
        """
        q = np.asarray(joint_values, dtype=np.float64)
        single = q.ndim == 1
        q = q.reshape(-1, len(self.joint_names))
        model_q = np.empty_like(q)
        model_q[:, self._columns] = q
        poses = self.model.forward(model_q)[:, self._rows]
        return poses[0] if single else poses

    def palm_T_links_by_name(self, joint_positions: Sequence[Mapping[str, float]]):
        """palm_T_link (N, L, 4, 4) for N joint-position mappings (rad by joint name)."""
        q = np.array([[float(m[n]) for n in self.joint_names] for m in joint_positions])
        return self.palm_T_links(q.reshape(-1, len(self.joint_names)))


@lru_cache(maxsize=1)
def default_hand_geometry() -> HandGeometry:
    """The shipped hand's geometry, parsed once."""
    return HandGeometry()
