"""A PyBullet scene for grasp trials: static housing and object, the hand placed kinematically."""

from __future__ import annotations

import contextlib
import ctypes
import os
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.transforms import invert, pybullet_from_se3, se3, se3_from_pybullet


@contextlib.contextmanager
def quiet_c_output() -> Iterator[None]:
    """PyBullet's C code prints banners to fd 1/2 at import and connect: keep them out of ours."""
    try:
        saved = [os.dup(1), os.dup(2)]
    except OSError:
        yield
        return
    devnull = os.open(os.devnull, os.O_WRONLY)
    libc = ctypes.CDLL(None)
    try:
        os.dup2(devnull, 1)
        os.dup2(devnull, 2)
        yield
    finally:
        libc.fflush(None)
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, devnull):
            os.close(fd)


with quiet_c_output():
    import pybullet as pybullet  # re-exported: import it from here to have its banner silenced

from sim.hand_spec import ALL_JOINT_NAMES, ALL_LINK_NAMES, FINGERS  # noqa: E402
from sim.wrist import DEFAULT_WRIST, WristCylinder  # noqa: E402

PALM_LINK = -1  # PyBullet's index of the base link


@dataclass(frozen=True)
class BoxObstacle:
    """A static box: full `size` (3,) m and `world_T_box` 4x4 pose of its centre."""

    size: tuple[float, float, float]
    world_T_box: NDArray[np.float64]


@dataclass(frozen=True)
class MeshBody:
    """A static triangle mesh (vertices (V, 3) m, faces (F, 3) int) at pose `world_T_body`."""

    vertices: NDArray[np.float64]
    faces: NDArray[np.int64]
    world_T_body: NDArray[np.float64]


def self_collision_pairs(link_index: dict[str, int]) -> list[tuple[int, int]]:
    """Link pairs of the hand that can collide with each other.

    The thumb against every phalanx of the other fingers and the palm (its metacarpal excepted:
    it sits in the thenar region of the palm), and the middle and distal phalanges of each finger
    against the palm. The four fingers flex in parallel planes 3 mm apart and never meet.
    """
    thumb = [f"thumb_{p}" for p in ("proximal", "middle", "distal")]
    others = [n for n in link_index if n != "palm" and not n.startswith("thumb")]
    pairs = [(t, o) for t in thumb for o in others] + [
        ("thumb_middle", "palm"),
        ("thumb_distal", "palm"),
    ]
    pairs += [(n, "palm") for n in others if not n.endswith("proximal")]
    return [(link_index[a], link_index[b]) for a, b in pairs]


def add_static_mesh(client: int, body: MeshBody) -> int:
    """A static concave triangle-mesh body in PyBullet client `client`, at zero collision margin.

    Mesh shapes get a 1 mm collision margin by default, and every distance query on them then
    reads 1 mm short; at zero margin the distances are the true ones.
    """
    p = pybullet
    shape = p.createCollisionShape(
        p.GEOM_MESH,
        vertices=np.asarray(body.vertices, dtype=np.float64).tolist(),
        indices=np.asarray(body.faces, dtype=np.int32).reshape(-1).tolist(),
        flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
        physicsClientId=client,
    )
    if shape < 0:
        raise RuntimeError("PyBullet refused the collision mesh")
    position, xyzw = pybullet_from_se3(body.world_T_body)
    body_id: int = p.createMultiBody(0.0, shape, -1, position, xyzw, physicsClientId=client)
    p.changeDynamics(body_id, -1, collisionMargin=0.0, physicsClientId=client)
    return body_id


MAX_COMPOUND_CHILDREN = 16
"""PyBullet's createCollisionShapeArray keeps only the first 16 shapes and drops the rest
without a word (checked: 17 boxes give 16 children), so larger box sets are split."""


def add_static_boxes(client: int, boxes: Sequence[BoxObstacle]) -> list[int]:
    """Static bodies holding all `boxes` (the housing panels) in PyBullet client `client`, at
    most MAX_COMPOUND_CHILDREN boxes each."""
    p = pybullet
    bodies = []
    for start in range(0, len(boxes), MAX_COMPOUND_CHILDREN):
        chunk = boxes[start : start + MAX_COMPOUND_CHILDREN]
        poses = [pybullet_from_se3(b.world_T_box) for b in chunk]
        shape = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_BOX] * len(chunk),
            halfExtents=[[s / 2.0 for s in b.size] for b in chunk],
            collisionFramePositions=[pose[0] for pose in poses],
            collisionFrameOrientations=[pose[1] for pose in poses],
            physicsClientId=client,
        )
        bodies.append(
            p.createMultiBody(0.0, shape, -1, [0, 0, 0], [0, 0, 0, 1], physicsClientId=client)
        )
    return bodies


class GraspScene:
    """One PyBullet DIRECT client holding the environment, the target object and the hand.

    The object and environment are static (mass 0, concave meshes allowed); the hand is moved by
    resetting its base pose and joints, and collisions are queried without stepping dynamics.
    """

    def __init__(
        self,
        hand_urdf: str,
        target: MeshBody,
        boxes: Sequence[BoxObstacle] = (),
        obstacles: Sequence[MeshBody] = (),
        wrist: Sequence[WristCylinder] = DEFAULT_WRIST,
    ) -> None:
        with quiet_c_output():
            self.client = pybullet.connect(pybullet.DIRECT)
        self._p = pybullet
        self.object_id = add_static_mesh(self.client, target)
        self.environment_ids: list[int] = []
        if boxes:
            self.environment_ids.extend(add_static_boxes(self.client, boxes))
        self.environment_ids += [add_static_mesh(self.client, m) for m in obstacles]
        with quiet_c_output():
            self.hand_id = pybullet.loadURDF(
                hand_urdf,
                useFixedBase=True,
                flags=pybullet.URDF_USE_SELF_COLLISION
                | pybullet.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
                physicsClientId=self.client,
            )
        names = {}
        for j in range(pybullet.getNumJoints(self.hand_id, physicsClientId=self.client)):
            info = pybullet.getJointInfo(self.hand_id, j, physicsClientId=self.client)
            names[info[1].decode()] = j
            names[info[12].decode()] = j  # child link index == joint index
        self.joint_index = {n: names[n] for n in ALL_JOINT_NAMES}
        self.link_index = {"palm": PALM_LINK} | {n: names[n] for n in ALL_LINK_NAMES if n != "palm"}
        self.joint_indices = [self.joint_index[n] for n in ALL_JOINT_NAMES]
        self.finger_link_indices = {
            f.name: [self.link_index[n] for n in f.link_names] for f in FINGERS
        }
        self.finger_joint_indices = {
            f.name: [self.joint_index[n] for n in f.flex_joint_names] for f in FINGERS
        }
        self.link_of_index = {i: n for n, i in self.link_index.items()}
        # PyBullet poses the base by its inertial frame; the palm frame is the URDF link frame.
        dynamics = pybullet.getDynamicsInfo(self.hand_id, PALM_LINK, physicsClientId=self.client)
        self._palm_T_inertial = se3_from_pybullet(dynamics[3], dynamics[4])
        self._inertial_T_palm = invert(self._palm_T_inertial)
        self.wrist_id = self._add_wrist(wrist)
        self.self_collision_pairs = self_collision_pairs(self.link_index)
        self.self_collision_links = sorted(
            {link for pair in self.self_collision_pairs for link in pair}
        )

    def _add_wrist(self, wrist: Sequence[WristCylinder]) -> int:
        """The wrist behind the hand (`wrist`'s cylinders, by default the flange adapter and
        tool flange along the tool axis), as a separate body in the palm frame placed with
        `set_wrist_pose`; parked far away."""
        p = self._p
        poses = [pybullet_from_se3(c.palm_T_cylinder) for c in wrist]
        shape = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_CYLINDER] * len(wrist),
            radii=[c.radius for c in wrist],
            lengths=[c.length for c in wrist],
            collisionFramePositions=[pose[0] for pose in poses],
            collisionFrameOrientations=[pose[1] for pose in poses],
            physicsClientId=self.client,
        )
        wrist_id: int = p.createMultiBody(
            0.0, shape, -1, [1e3, -1e3, 1e3], physicsClientId=self.client
        )
        return wrist_id

    def close(self) -> None:
        with contextlib.suppress(Exception):
            self._p.disconnect(self.client)

    # --- hand placement -------------------------------------------------------------------
    def set_palm_pose(self, world_T_palm: NDArray[np.float64]) -> None:
        position, xyzw = pybullet_from_se3(world_T_palm @ self._palm_T_inertial)
        self._p.resetBasePositionAndOrientation(
            self.hand_id, position, xyzw, physicsClientId=self.client
        )

    def set_wrist_pose(self, world_T_palm: NDArray[np.float64] | None) -> None:
        """Put the wrist where it is with the palm at `world_T_palm` (None: park it)."""
        pose = se3(None, [1e3, -1e3, 1e3]) if world_T_palm is None else world_T_palm
        position, xyzw = pybullet_from_se3(pose)
        self._p.resetBasePositionAndOrientation(
            self.wrist_id, position, xyzw, physicsClientId=self.client
        )

    def wrist_touches_environment(self) -> bool:
        """True if the wrist overlaps the housing or another part."""
        return self._overlaps_environment(self.wrist_id)

    def open_hand(self, thumb_yaw: float, thumb_roll: float) -> None:
        """Open every finger (flexion 0) with the thumb's yaw and roll (rad) set."""
        self.set_joints(self.joint_indices, np.zeros(len(self.joint_indices)))
        self.set_joints(
            [self.joint_index["thumb_yaw"], self.joint_index["thumb_roll"]], [thumb_yaw, thumb_roll]
        )

    def set_joints(self, indices: Sequence[int], angles: Iterable[float]) -> None:
        """Reset hand joints (by PyBullet index) to angles in rad, in one call."""
        self._p.resetJointStatesMultiDof(
            self.hand_id, list(indices), [[float(a)] for a in angles], physicsClientId=self.client
        )

    def joint_positions(self) -> NDArray[np.float64]:
        """Joint angles (17,) rad in ALL_JOINT_NAMES order."""
        states = self._p.getJointStates(
            self.hand_id, self.joint_indices, physicsClientId=self.client
        )
        return np.array([s[0] for s in states])

    # --- queries ------------------------------------------------------------------------
    def overlaps(
        self, tolerance: float, links: set[int] | None = None
    ) -> list[tuple[int, int, float]]:
        """Hand links overlapping anything deeper than `tolerance` m: (link, other body, distance).

        Every query is a fresh getClosestPoints (no contact cache), so the answer depends only on
        the current pose. Self-collision covers the pairs that can meet (SELF_COLLISION_PAIRS);
        a self overlap is reported once for each of its two links. `links` limits the self pairs
        checked to those involving these links (None: all).
        """
        p = self._p
        found = []
        for body in (self.object_id, *self.environment_ids):
            for c in p.getClosestPoints(self.hand_id, body, 0.0, physicsClientId=self.client):
                if c[8] < -tolerance:
                    found.append((c[3], body, c[8]))
        boxes = {
            link: p.getAABB(self.hand_id, link, physicsClientId=self.client)
            for link in self.self_collision_links
        }
        for a, b in self.self_collision_pairs:
            if links is not None and a not in links and b not in links:
                continue
            (a_lo, a_hi), (b_lo, b_hi) = boxes[a], boxes[b]
            if any(a_lo[i] > b_hi[i] or b_lo[i] > a_hi[i] for i in range(3)):
                continue  # bounding boxes apart: no overlap possible
            for c in p.getClosestPoints(
                self.hand_id,
                self.hand_id,
                0.0,
                linkIndexA=a,
                linkIndexB=b,
                physicsClientId=self.client,
            ):
                if c[8] < -tolerance:
                    found.append((a, self.hand_id, c[8]))
                    found.append((b, self.hand_id, c[8]))
                    break
        return found

    def object_overlap(self) -> float:
        """Deepest overlap (m, >= 0) of any hand link with the object."""
        points = self._p.getClosestPoints(
            self.hand_id, self.object_id, 0.0, physicsClientId=self.client
        )
        return max((-c[8] for c in points), default=0.0)

    def touches_environment(self) -> bool:
        """True if any hand link overlaps the housing or another part (distance < 0)."""
        return self._overlaps_environment(self.hand_id)

    def _overlaps_environment(self, body_id: int) -> bool:
        return any(
            c[8] < 0.0
            for body in self.environment_ids
            for c in self._p.getClosestPoints(body_id, body, 0.0, physicsClientId=self.client)
        )

    def link_distance(self, link: int, body: int, max_distance: float) -> float:
        """Signed closest distance (m; negative = penetration) of a hand link to a body, or inf."""
        points = self._p.getClosestPoints(
            self.hand_id, body, max_distance, linkIndexA=link, physicsClientId=self.client
        )
        return min((c[8] for c in points), default=float("inf"))

    def link_centers_world(self, links: Sequence[int]) -> NDArray[np.float64]:
        """Geometric centres (N, 3) m of hand links in the world (inertial origin = box centre)."""
        p = self._p
        centers = []
        for link in links:
            if link == PALM_LINK:
                # The base's reported pose is its inertial frame, i.e. the palm box centre.
                centers.append(
                    p.getBasePositionAndOrientation(self.hand_id, physicsClientId=self.client)[0]
                )
            else:
                centers.append(p.getLinkState(self.hand_id, link, physicsClientId=self.client)[0])
        return np.asarray(centers, dtype=np.float64)

    def palm_pose(self) -> NDArray[np.float64]:
        """world_T_palm (4x4) of the palm frame."""
        position, xyzw = self._p.getBasePositionAndOrientation(
            self.hand_id, physicsClientId=self.client
        )
        return se3_from_pybullet(position, xyzw) @ self._inertial_T_palm

    def ray_hits(self, starts: NDArray[np.float64], ends: NDArray[np.float64]) -> NDArray[np.bool_]:
        """Whether each ray (start -> end, m) hits the environment or the object (not the hand).

        Rays stop at the first body, so the hand is first parked out of the way.
        """
        self.set_palm_pose(se3(None, [1e3, 1e3, 1e3]))
        hits = np.zeros(len(starts), dtype=bool)
        batch = 16384 // 2
        for i in range(0, len(starts), batch):
            results = self._p.rayTestBatch(
                starts[i : i + batch].tolist(),
                ends[i : i + batch].tolist(),
                physicsClientId=self.client,
            )
            hits[i : i + batch] = [r[0] >= 0 and r[0] != self.hand_id for r in results]
        return hits
