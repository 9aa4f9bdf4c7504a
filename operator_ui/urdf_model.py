"""URDF trees (revolute and fixed joints, box and cylinder visuals) with batched FK."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from operator_ui.errors import UrdfModelError
from sim.transforms import se3


@dataclass(frozen=True)
class LinkVisual:
    """The displayed shape of a link: a triangle mesh already placed in the link frame (m)."""

    link: str
    vertices: NDArray[np.float32]
    faces: NDArray[np.uint32]
    rgb: tuple[int, int, int]


@dataclass(frozen=True)
class UrdfJoint:
    """A joint: `parent_T_origin` 4x4; `axis` (3,) unit vector in the child frame; type."""

    name: str
    kind: str
    parent: str
    child: str
    parent_T_origin: NDArray[np.float64]
    axis: NDArray[np.float64]


def box_mesh(size: ArrayLike, center: ArrayLike = (0.0, 0.0, 0.0)):
    """Vertices (8, 3) float32 and outward faces (12, 3) uint32 of an axis-aligned box (m)."""
    half = np.asarray(size, dtype=np.float64) / 2.0
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float)
    vertices = corners * half + np.asarray(center, dtype=np.float64)
    faces = np.array(
        [
            [0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5],  # -x, +x
            [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],  # -y, +y
            [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3],  # -z, +z
        ],
        dtype=np.uint32,
    )  # fmt: skip
    return vertices.astype(np.float32), faces


def cylinder_mesh(radius: float, length: float, sections: int = 20):
    """Vertices and faces of a closed cylinder along z, centred on the origin (m)."""
    angles = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    ring = np.stack([radius * np.cos(angles), radius * np.sin(angles)], axis=1)
    bottom = np.hstack([ring, np.full((sections, 1), -length / 2.0)])
    top = np.hstack([ring, np.full((sections, 1), length / 2.0)])
    vertices = np.vstack([bottom, top, [[0, 0, -length / 2.0]], [[0, 0, length / 2.0]]])
    i = np.arange(sections)
    j = (i + 1) % sections
    nb, nt = 2 * sections, 2 * sections + 1
    side = np.concatenate(
        [np.stack([i, j, j + sections], 1), np.stack([i, j + sections, i + sections], 1)]
    )
    caps = np.concatenate(
        [
            np.stack([np.full(sections, nb), j, i], 1),
            np.stack([np.full(sections, nt), i + sections, j + sections], 1),
        ]
    )
    return vertices.astype(np.float32), np.concatenate([side, caps]).astype(np.uint32)


def _origin(element: ET.Element | None) -> NDArray[np.float64]:
    if element is None:
        return np.eye(4)
    xyz = [float(v) for v in element.get("xyz", "0 0 0").split()]
    rpy = [float(v) for v in element.get("rpy", "0 0 0").split()]
    return se3(Rotation.from_euler("xyz", rpy).as_matrix(), xyz)


def _visual(link: ET.Element) -> LinkVisual | None:
    visual = link.find("visual")
    if visual is None:
        return None
    origin = _origin(visual.find("origin"))
    geometry = visual.find("geometry")
    box = geometry.find("box") if geometry is not None else None
    cylinder = geometry.find("cylinder") if geometry is not None else None
    if box is not None:
        vertices, faces = box_mesh([float(v) for v in box.get("size", "").split()])
    elif cylinder is not None:
        vertices, faces = cylinder_mesh(
            float(cylinder.get("radius")), float(cylinder.get("length"))
        )
    else:
        raise UrdfModelError(
            f"link {link.get('name')}: only box and cylinder visuals are supported"
        )
    placed = vertices.astype(np.float64) @ origin[:3, :3].T + origin[:3, 3]
    color = visual.find("material/color")
    rgba = [float(v) for v in color.get("rgba").split()] if color is not None else [0.7] * 3
    rgb = tuple(int(round(255 * c)) for c in rgba[:3])
    return LinkVisual(link.get("name"), placed.astype(np.float32), faces, rgb)  # type: ignore[arg-type]


class UrdfModel:
    """A URDF tree with batched forward kinematics.

    `links` are in topological order (root first); `joint_names` are the movable joints, in the
    order their values are expected by `forward`.
    """

    def __init__(self, urdf_text: str) -> None:
        root = ET.fromstring(urdf_text)
        self.name = root.get("name", "")
        link_elements = {link.get("name"): link for link in root.findall("link")}
        joints = []
        for element in root.findall("joint"):
            kind = element.get("type")
            if kind not in ("revolute", "continuous", "fixed"):
                raise UrdfModelError(f"joint {element.get('name')}: type {kind!r} not supported")
            axis = (
                np.array([float(v) for v in element.find("axis").get("xyz").split()])
                if element.find("axis") is not None
                else np.array([1.0, 0.0, 0.0])
            )
            joints.append(
                UrdfJoint(
                    name=element.get("name"),
                    kind=kind,
                    parent=element.find("parent").get("link"),
                    child=element.find("child").get("link"),
                    parent_T_origin=_origin(element.find("origin")),
                    axis=axis / np.linalg.norm(axis),
                )
            )
        children = {j.child for j in joints}
        roots = [name for name in link_elements if name not in children]
        if len(roots) != 1:
            raise UrdfModelError(f"URDF {self.name!r} must have exactly one root link, has {roots}")
        self.root = roots[0]
        by_parent: dict[str, list[UrdfJoint]] = {}
        for joint in joints:
            by_parent.setdefault(joint.parent, []).append(joint)
        ordered: list[UrdfJoint] = []
        pending = list(reversed(by_parent.get(self.root, [])))
        while pending:  # depth-first, children in document order
            joint = pending.pop()
            ordered.append(joint)
            pending.extend(reversed(by_parent.get(joint.child, [])))
        self.joints: tuple[UrdfJoint, ...] = tuple(ordered)
        self.links: tuple[str, ...] = (self.root,) + tuple(j.child for j in ordered)
        self.link_index = {name: i for i, name in enumerate(self.links)}
        self.joint_names: tuple[str, ...] = tuple(j.name for j in ordered if j.kind != "fixed")
        visuals = (_visual(link_elements[name]) for name in self.links)
        self.visuals: tuple[LinkVisual, ...] = tuple(v for v in visuals if v is not None)

    @classmethod
    def from_file(cls, path: str | Path) -> UrdfModel:
        return cls(Path(path).read_text())

    def forward(self, joint_values: ArrayLike) -> NDArray[np.float64]:
        """root_T_link (N, L, 4, 4) for joint values (N, J) rad in `joint_names` order.

        A (J,) input gives (L, 4, 4). Links are in `links` order.
        """
        q = np.asarray(joint_values, dtype=np.float64)
        single = q.ndim == 1
        q = q.reshape(-1, len(self.joint_names))
        n = q.shape[0]
        column = {name: i for i, name in enumerate(self.joint_names)}
        poses = np.empty((n, len(self.links), 4, 4))
        poses[:, 0] = np.eye(4)
        for k, joint in enumerate(self.joints, start=1):
            local = np.broadcast_to(joint.parent_T_origin, (n, 4, 4)).copy()
            if joint.kind != "fixed":
                rotation = _axis_angle(joint.axis, q[:, column[joint.name]])
                local[:, :3, :3] = joint.parent_T_origin[:3, :3] @ rotation
            poses[:, k] = poses[:, self.link_index[joint.parent]] @ local
        return poses[0] if single else poses


def _axis_angle(axis: NDArray[np.float64], angles: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation matrices (N, 3, 3) about a unit `axis` by `angles` (N,) rad (Rodrigues)."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    s = np.sin(angles)[:, None, None]
    c = np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def wxyz_positions(poses: ArrayLike) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """(w, x, y, z) quaternions (N, 4) and positions (N, 3), float32, of 4x4 poses (N, 4, 4)."""
    matrices = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    xyzw = Rotation.from_matrix(matrices[:, :3, :3]).as_quat()
    wxyz = np.concatenate([xyzw[:, 3:], xyzw[:, :3]], axis=1)
    return wxyz.astype(np.float32), matrices[:, :3, 3].astype(np.float32)
