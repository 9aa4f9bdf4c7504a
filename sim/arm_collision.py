"""The arm's links against the appliance: a PyBullet world of the arm URDF, housing and parts.

World = the appliance frame (as in generation). The arm (assets/arm/sda5f.urdf, root the
torso link) stands at `appliance_T_base`; the housing panels and the parts are static bodies.
Joint angles are set kinematically and the contacts queried without stepping dynamics.
"""

from __future__ import annotations

import contextlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from sim.arm_chain import ARM_JOINT_NAMES, ARM_ROOT_LINK, TOOL0_LINK
from sim.errors import ArmModelError
from sim.physics_scene import (
    BoxObstacle,
    MeshBody,
    add_static_boxes,
    add_static_mesh,
    pybullet,
    quiet_c_output,
)
from sim.scene_spec import SceneSpec
from sim.transforms import invert, pybullet_from_se3, se3_from_pybullet

BASE_INDEX = -1  # PyBullet's index of the root link


@dataclass(frozen=True)
class ArmContact:
    """An arm or hand link closer than the clearance to a body: `link` name, `body` name,
    `distance` m (negative = penetration), `part` "arm" or "hand"."""

    link: str
    body: str
    distance: float
    part: str = "arm"  # "arm" or "hand": whose link

    def describe(self) -> str:
        what = f"{self.part} link {self.link}"
        if self.body == "the floor":
            return f"{what} {-self.distance * 1e3:.1f} mm below the floor"
        depth = f"{-self.distance * 1e3:.1f} mm into" if self.distance < 0 else "touching"
        return f"{what} {depth} {self.body}"


@dataclass(frozen=True)
class CarriedHand:
    """The hand on the flange: its URDF (root link the palm) mounted at `tool0_T_palm` (4x4)."""

    urdf: str
    tool0_T_palm: NDArray[np.float64]


class ArmCollisionWorld:
    """One PyBullet DIRECT client: the arm at `appliance_T_base` (4x4), the housing `boxes` and
    the named `parts` (static meshes), in one world frame (the appliance frame unless the
    caller places everything in another). `clearance_m`: a link nearer than this to a body
    counts as a contact. `skip_links`: arm links left out of the check (e.g. the torso column).
    `hand` rides on tool0 and its links are checked like the arm's, in the posture given to
    `set_joints`; `floor_z` (m, world z): a checked link reaching below it is a contact with
    "the floor". `hand_blockers` (static meshes, e.g. the parts) are not obstacles: they are
    what the hand may touch, asked about by `hand_links_on_blockers`."""

    def __init__(
        self,
        arm_urdf: str,
        appliance_T_base: ArrayLike,
        boxes: Sequence[BoxObstacle] = (),
        parts: Sequence[tuple[str, MeshBody]] = (),
        clearance_m: float = 0.0,
        skip_links: Sequence[str] = (),
        hand: CarriedHand | None = None,
        floor_z: float | None = None,
        hand_blockers: Sequence[MeshBody] = (),
    ) -> None:
        if not (np.isfinite(clearance_m) and clearance_m >= 0.0):
            raise ArmModelError(f"clearance_m {clearance_m!r} invalid (accepted: >= 0 m)")
        if floor_z is not None and not np.isfinite(floor_z):
            raise ArmModelError(f"floor_z {floor_z!r} invalid (accepted: a finite height, m)")
        self.clearance_m = float(clearance_m)
        self.floor_z = floor_z
        with quiet_c_output():
            self.client = pybullet.connect(pybullet.DIRECT)
        try:
            self._bodies: dict[int, str] = {}
            for body in add_static_boxes(self.client, boxes):
                self._bodies[body] = "the housing"
            for name, mesh in parts:
                self._bodies[add_static_mesh(self.client, mesh)] = f"part {name}"
            with quiet_c_output():
                self.arm_id = pybullet.loadURDF(
                    arm_urdf, useFixedBase=True, physicsClientId=self.client
                )
            self._index_links(skip_links)
            self._hand_body = None if hand is None else _HandBody(self.client, hand)
            self._blockers = [add_static_mesh(self.client, mesh) for mesh in hand_blockers]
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

    def set_joints(self, arm_q: ArrayLike, hand_joints: Mapping[str, float] | None = None) -> None:
        """Set the 7 arm joints (rad, S..T) and the carried hand's joints (rad by name; those
        not given keep their angles, 0 at first)."""
        q = np.asarray(arm_q, dtype=np.float64)
        if q.shape != (len(self._joints),) or not np.all(np.isfinite(q)):
            raise ArmModelError(f"expected {len(self._joints)} finite joint angles (rad)")
        for j, angle in zip(self._joints, q, strict=True):
            pybullet.resetJointState(self.arm_id, j, float(angle), physicsClientId=self.client)
        if self._hand_body is not None:
            self._hand_body.set_joints(hand_joints or {})
            self._hand_body.place(self.link_pose(TOOL0_LINK))

    def set_hand_joints(self, hand_joints: Mapping[str, float]) -> None:
        """Set some of the carried hand's joints (rad by name), the arm where it is."""
        if self._hand_body is None:
            raise ArmModelError("this collision world carries no hand")
        self._hand_body.set_joints(hand_joints)

    def hand_links_on_blockers(self, links: Sequence[str] | None = None) -> set[str]:
        """Names of the carried hand's links (of `links`, default all) overlapping a blocker,
        at the joints last set."""
        if self._hand_body is None:
            return set()
        hand, touched = self._hand_body, set()
        indices: list[int | None] = (
            [None] if links is None else [hand.link_index[name] for name in links]
        )
        for blocker in self._blockers:
            for index in indices:
                only: dict[str, int] = {} if index is None else {"linkIndexA": index}
                for point in pybullet.getClosestPoints(
                    hand.body, blocker, 0.0, physicsClientId=self.client, **only
                ):
                    if point[8] < 0.0:
                        touched.add(hand.link_names[point[3]])
        return touched

    def contacts(
        self, arm_q: ArrayLike, hand_joints: Mapping[str, float] | None = None
    ) -> list[ArmContact]:
        """Arm (and carried hand) links within the clearance of a body at `arm_q` (7,) rad and
        `hand_joints` (rad by name), nearest first."""
        self.set_joints(arm_q, hand_joints)
        p, client = pybullet, self.client
        found: dict[tuple[str, str, str], float] = {}
        checked = [("arm", self.arm_id, self._checked, self.link_names)]
        if self._hand_body is not None:
            hand = self._hand_body
            checked.append(("hand", hand.body, list(hand.link_names), hand.link_names))

        def note(part: str, link: str, body: str, distance: float) -> None:
            key = (part, link, body)
            found[key] = min(distance, found.get(key, np.inf))

        for part, multibody, links, names in checked:
            wanted = set(links)
            for body, body_name in self._bodies.items():
                for point in p.getClosestPoints(
                    multibody, body, self.clearance_m, physicsClientId=client
                ):
                    if point[3] in wanted and point[8] < self.clearance_m:
                        note(part, names[point[3]], body_name, point[8])
            if self.floor_z is not None:
                for i in links:
                    low = p.getAABB(multibody, i, physicsClientId=client)[0][2]
                    if low < self.floor_z:
                        note(part, names[i], "the floor", low - self.floor_z)
        return sorted(
            (ArmContact(link, body, float(d), part) for (part, link, body), d in found.items()),
            key=lambda c: c.distance,
        )

    def first_contact(
        self, arm_q: ArrayLike, hand_joints: Mapping[str, float] | None = None
    ) -> ArmContact | None:
        """The deepest contact at `arm_q` (and `hand_joints`), or None when all is clear."""
        found = self.contacts(arm_q, hand_joints)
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


class _HandBody:
    """The carried hand's multibody in a client: placed by its palm, posed by joint name."""

    def __init__(self, client: int, hand: CarriedHand) -> None:
        p = pybullet
        self.client, self.tool0_T_palm = client, np.asarray(hand.tool0_T_palm, dtype=np.float64)
        with quiet_c_output():
            # A free base (never stepped): a fixed one is static, and PyBullet reports no
            # distances between static bodies (the housing and the parts are static).
            self.body = p.loadURDF(hand.urdf, useFixedBase=False, physicsClientId=client)
        root = p.getBodyInfo(self.body, physicsClientId=client)[0].decode()
        self.link_names: dict[int, str] = {BASE_INDEX: root}
        self._joints: dict[str, int] = {}
        for j in range(p.getNumJoints(self.body, physicsClientId=client)):
            info = p.getJointInfo(self.body, j, physicsClientId=client)
            self.link_names[j] = info[12].decode()
            if info[2] != p.JOINT_FIXED:
                self._joints[info[1].decode()] = j
        self.link_index = {name: index for index, name in self.link_names.items()}
        dynamics = p.getDynamicsInfo(self.body, BASE_INDEX, physicsClientId=client)
        self._palm_T_inertial = se3_from_pybullet(dynamics[3], dynamics[4])

    def set_joints(self, joints: Mapping[str, float]) -> None:
        p = pybullet
        unknown = sorted(set(joints) - set(self._joints))
        if unknown:
            raise ArmModelError(f"the hand model has no joints {unknown}")
        for name, angle in joints.items():
            if not np.isfinite(angle):
                raise ArmModelError(f"hand joint {name} angle {angle!r} is not finite")
            p.resetJointState(self.body, self._joints[name], float(angle),
                              physicsClientId=self.client)  # fmt: skip

    def place(self, world_T_tool0: NDArray[np.float64]) -> None:
        p = pybullet
        # Like the arm's base, the hand's root is placed by its inertial frame.
        pose = world_T_tool0 @ self.tool0_T_palm @ self._palm_T_inertial
        position, xyzw = pybullet_from_se3(pose)
        p.resetBasePositionAndOrientation(self.body, position, xyzw, physicsClientId=self.client)


__all__ = ["ArmCollisionWorld", "ArmContact", "CarriedHand"]
