"""The arm's links against the appliance: a PyBullet world of the arm URDF, housing and parts.

World = the appliance frame (as in generation). The arm (assets/arm/sda5f.urdf, root the
torso link) stands at `appliance_T_base`; the housing panels and the parts are static bodies.
Joint angles are set kinematically and the contacts queried without stepping dynamics.
"""

from __future__ import annotations

import contextlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.arm_chain import ARM_JOINT_NAMES, ARM_ROOT_LINK, TOOL0_LINK
from sim.errors import ArmModelError
from sim.physics_scene import (
    BoxObstacle,
    MeshBody,
    _quiet_c_output,
    add_static_boxes,
    add_static_mesh,
    pybullet,
)
from sim.scene_spec import SceneSpec
from sim.transforms import invert, pybullet_from_se3, se3_from_pybullet

BASE_INDEX = -1  # PyBullet's index of the root link


@dataclass(frozen=True)
class ArmContact:
    """An arm link closer than the clearance to a body: `link` name, `body` name, `distance` m
    (negative = penetration)."""

    link: str
    body: str
    distance: float

    def describe(self) -> str:
        what = f"arm link {self.link}" if self.link.startswith(("link_", "torso")) else self.link
        if self.body == "the floor":
            return f"{what} {-self.distance * 1e3:.1f} mm below the floor"
        depth = f"{-self.distance * 1e3:.1f} mm into" if self.distance < 0 else "touching"
        return f"{what} {depth} {self.body}"


@dataclass(frozen=True)
class ToolBox:
    """A box carried by tool0 (e.g. the palm): `name`, full `size` (3,) m, `tool0_T_box` 4x4."""

    name: str
    size: tuple[float, float, float]
    tool0_T_box: NDArray[np.float64]


class ArmCollisionWorld:
    """One PyBullet DIRECT client: the arm at `appliance_T_base` (4x4), the housing `boxes` and
    the named `parts` (static meshes), in one world frame (the appliance frame unless the
    caller places everything in another). `clearance_m`: a link nearer than this to a body
    counts as a contact. `skip_links`: arm links left out of the check (e.g. the torso column).
    `tool_boxes` ride on tool0 and are checked like links; `floor_z` (m, world z): a checked
    link reaching below it is a contact with "the floor"."""

    def __init__(
        self,
        arm_urdf: str,
        appliance_T_base: ArrayLike,
        boxes: Sequence[BoxObstacle] = (),
        parts: Sequence[tuple[str, MeshBody]] = (),
        clearance_m: float = 0.0,
        skip_links: Sequence[str] = (),
        tool_boxes: Sequence[ToolBox] = (),
        floor_z: float | None = None,
    ) -> None:
        if not (np.isfinite(clearance_m) and clearance_m >= 0.0):
            raise ArmModelError(f"clearance_m {clearance_m!r} invalid (accepted: >= 0 m)")
        if floor_z is not None and not np.isfinite(floor_z):
            raise ArmModelError(f"floor_z {floor_z!r} invalid (accepted: a finite height, m)")
        self.clearance_m = float(clearance_m)
        self.floor_z = floor_z
        self._tool_boxes = list(tool_boxes)
        with _quiet_c_output():
            self.client = pybullet.connect(pybullet.DIRECT)
        try:
            self._bodies: dict[int, str] = {}
            if boxes:
                self._bodies[add_static_boxes(self.client, boxes)] = "the housing"
            for name, mesh in parts:
                self._bodies[add_static_mesh(self.client, mesh)] = f"part {name}"
            with _quiet_c_output():
                self.arm_id = pybullet.loadURDF(
                    arm_urdf, useFixedBase=True, physicsClientId=self.client
                )
            self._index_links(skip_links)
            self._tool_ids = [self._add_tool_box(box) for box in self._tool_boxes]
            self.set_base_pose(appliance_T_base)
        except Exception:
            self.close()
            raise

    @classmethod
    def for_scene(
        cls, spec: SceneSpec, arm_urdf: str, appliance_T_base: ArrayLike, clearance_m: float = 0.0
    ) -> ArmCollisionWorld:
        """The arm in a generation scene (appliance frame): its housing panels, the part being
        grasped and the other parts."""
        parts = [(f"{spec.component} (the grasped part)", spec.target)]
        parts += [(f"{i + 1} of the other parts", body) for i, body in enumerate(spec.obstacles)]
        return cls(arm_urdf, appliance_T_base, spec.boxes, parts, clearance_m)

    def _index_links(self, skip_links: Sequence[str]) -> None:
        p, client = pybullet, self.client
        names: dict[str, int] = {ARM_ROOT_LINK: BASE_INDEX}
        joints: dict[str, int] = {}
        for j in range(p.getNumJoints(self.arm_id, physicsClientId=client)):
            info = p.getJointInfo(self.arm_id, j, physicsClientId=client)
            joints[info[1].decode()] = j
            names[info[12].decode()] = j
        missing = [n for n in ARM_JOINT_NAMES if n not in joints]
        if missing:
            raise ArmModelError(f"arm model lacks the joints {missing}")
        self._joints = [joints[n] for n in ARM_JOINT_NAMES]
        self.link_names = {i: n for n, i in names.items()}
        self._checked = [i for n, i in names.items() if n not in set(skip_links)]
        dynamics = p.getDynamicsInfo(self.arm_id, BASE_INDEX, physicsClientId=client)
        self._base_T_inertial = se3_from_pybullet(dynamics[3], dynamics[4])

    def _add_tool_box(self, box: ToolBox) -> int:
        p = pybullet
        shape = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[v / 2.0 for v in box.size], physicsClientId=self.client
        )
        return p.createMultiBody(0.0, shape, -1, [0.0, 0.0, -1e3], physicsClientId=self.client)

    def set_base_pose(self, appliance_T_base: ArrayLike) -> None:
        """Place the arm base (the torso link) at `appliance_T_base` (4x4)."""
        pose = np.asarray(appliance_T_base, dtype=np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)):
            raise ArmModelError("appliance_T_base must be a finite 4x4 matrix")
        # PyBullet places a base by its inertial frame; the torso frame is the URDF link frame.
        position, xyzw = pybullet_from_se3(pose @ self._base_T_inertial)
        pybullet.resetBasePositionAndOrientation(
            self.arm_id, position, xyzw, physicsClientId=self.client
        )

    def set_joints(self, arm_q: ArrayLike) -> None:
        """Set the 7 arm joints (rad, S..T)."""
        q = np.asarray(arm_q, dtype=np.float64)
        if q.shape != (len(self._joints),) or not np.all(np.isfinite(q)):
            raise ArmModelError(f"expected {len(self._joints)} finite joint angles (rad)")
        for j, angle in zip(self._joints, q, strict=True):
            pybullet.resetJointState(self.arm_id, j, float(angle), physicsClientId=self.client)
        if self._tool_ids:
            world_T_tool0 = self.link_pose(TOOL0_LINK)
            for box, body in zip(self._tool_boxes, self._tool_ids, strict=True):
                position, xyzw = pybullet_from_se3(world_T_tool0 @ box.tool0_T_box)
                pybullet.resetBasePositionAndOrientation(
                    body, position, xyzw, physicsClientId=self.client
                )

    def contacts(self, arm_q: ArrayLike) -> list[ArmContact]:
        """Arm links within the clearance of a body at `arm_q` (7,) rad, nearest first."""
        self.set_joints(arm_q)
        p, client = pybullet, self.client
        found: dict[tuple[str, str], float] = {}

        def note(link: str, body: str, distance: float) -> None:
            found[(link, body)] = min(distance, found.get((link, body), np.inf))

        for body, body_name in self._bodies.items():
            for point in p.getClosestPoints(
                self.arm_id, body, self.clearance_m, physicsClientId=client
            ):
                if point[3] in self._checked and point[8] < self.clearance_m:
                    note(self.link_names[point[3]], body_name, point[8])
            for box, tool in zip(self._tool_boxes, self._tool_ids, strict=True):
                for point in p.getClosestPoints(
                    tool, body, self.clearance_m, physicsClientId=client
                ):
                    if point[8] < self.clearance_m:
                        note(box.name, body_name, point[8])
        if self.floor_z is not None:
            lows = [(self.link_names[i], p.getAABB(self.arm_id, i, physicsClientId=client)[0][2])
                    for i in self._checked]  # fmt: skip
            lows += [(b.name, p.getAABB(t, physicsClientId=client)[0][2])
                     for b, t in zip(self._tool_boxes, self._tool_ids, strict=True)]  # fmt: skip
            for name, low in lows:
                if low < self.floor_z:
                    note(name, "the floor", low - self.floor_z)
        return sorted(
            (ArmContact(link, body, float(d)) for (link, body), d in found.items()),
            key=lambda c: c.distance,
        )

    def first_contact(self, arm_q: ArrayLike) -> ArmContact | None:
        """The deepest contact at `arm_q`, or None when the arm is clear."""
        found = self.contacts(arm_q)
        return found[0] if found else None

    def link_pose(self, link: str) -> NDArray[np.float64]:
        """The URDF frame (4x4, appliance frame) of arm link `link` at the last joint angles."""
        index = {n: i for i, n in self.link_names.items()}[link]
        if index == BASE_INDEX:
            position, xyzw = pybullet.getBasePositionAndOrientation(
                self.arm_id, physicsClientId=self.client
            )
            return se3_from_pybullet(position, xyzw) @ invert(self._base_T_inertial)
        state = pybullet.getLinkState(
            self.arm_id, index, computeForwardKinematics=True, physicsClientId=self.client
        )
        return se3_from_pybullet(state[4], state[5])

    def close(self) -> None:
        with contextlib.suppress(Exception):
            pybullet.disconnect(self.client)

    def __enter__(self) -> ArmCollisionWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


__all__ = ["ArmCollisionWorld", "ArmContact", "ToolBox"]
