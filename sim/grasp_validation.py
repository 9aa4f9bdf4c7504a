"""Dynamic validation of a grasp in PyBullet: does the hand hold the part under gravity and
carry it out of the appliance? The protocol is docs/grasp_validation.md."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray

from mapping.frames import invert, pybullet_from_se3, rotation_angle_between, se3_from_pybullet
from sim.convex_parts import convex_pieces
from sim.hand_spec import ALL_JOINT_NAMES
from sim.physics_scene import (
    PALM_LINK,
    BoxObstacle,
    MeshBody,
    _quiet_c_output,
    pybullet,
    self_collision_pairs,
)

GRAVITY = 9.81  # m/s^2
# The six gravity directions of the hold test, in the appliance (world) frame.
GRAVITY_DIRECTIONS: dict[str, tuple[float, float, float]] = {
    "+x": (1.0, 0.0, 0.0),
    "-x": (-1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
    "+z": (0.0, 0.0, 1.0),
    "-z": (0.0, 0.0, -1.0),
}


@dataclass(frozen=True)
class ValidationConfig:
    """The validation protocol's parameters.

    - `joint_effort_limit_nm`: torque limit (N m) of every finger joint motor, i.e. the most the
      actuator squeezes through the coupling. 2 N m puts about 20 N on a distal phalanx 10 cm
      from the knuckle: half of an adult's index-finger tip force, a firm grip that does not
      crush a board or a capacitor.
    - `preload_rad`: how far past the contact posture (rad per flexion joint, up to its limit)
      the fingers are commanded, so that the motors press at their effort limit.
    - `friction`: Coulomb friction coefficient of hand, part and housing.
    - `squeeze_s`: time the fingers get to press before a test starts (s).
    - `gravity_s`: duration of each of the six gravity tests (s).
    - `extraction_distance_m`, `extraction_s`: the hand's travel along the extraction direction
      and its duration; `resistance_weights`: the constant force opposing it, in part weights.
    - `max_translation_m`, `max_rotation_rad`: the part held = it moved less than this relative
      to the palm from the AT's pose; `min_extraction_travel`: share of the hand's travel the
      part must make along the extraction direction.
    """

    joint_effort_limit_nm: float = 2.0
    preload_rad: float = 0.25
    friction: float = 0.5
    time_step_s: float = 1.0 / 240.0
    squeeze_s: float = 0.25
    gravity_s: float = 1.0
    extraction_distance_m: float = 0.10
    extraction_s: float = 1.0
    resistance_weights: float = 1.0
    max_translation_m: float = 0.02
    max_rotation_rad: float = math.radians(15.0)
    min_extraction_travel: float = 0.8
    palm_constraint_force_n: float = 2000.0
    joint_max_velocity: float = 1.0  # rad/s: the fingers close onto the part, not slam into it
    finger_drive: str = "tendon"  # "tendon" (torque at the effort limit) or "position"
    joint_damping: float = 0.05  # N m s/rad, of every flexion joint


@dataclass(frozen=True)
class GraspValidation:
    """What the simulation showed: per gravity direction (keys of GRAVITY_DIRECTIONS) whether the
    part stayed in the hand and how far it moved relative to the palm (m, rad); the extraction's
    success, the part's displacement relative to the palm and its travel along the extraction
    direction (m); `robustness` in [0, 1] = (directions held / 6 + extracted) / 2."""

    holds: dict[str, bool]
    translation_m: dict[str, float]
    rotation_rad: dict[str, float]
    extracted: bool
    extraction_translation_m: float
    extraction_rotation_rad: float
    extraction_travel_m: float

    @property
    def directions_held(self) -> int:
        return sum(self.holds.values())

    @property
    def robustness(self) -> float:
        return 0.5 * self.directions_held / len(GRAVITY_DIRECTIONS) + 0.5 * float(self.extracted)


@dataclass(frozen=True)
class PartSpec:
    """The free part: its mesh (object frame), pose in the world, mass (kg), COM (3,) m in the
    object frame and unit extraction direction (3,) in the world frame."""

    target: MeshBody
    mass: float
    com_object: NDArray[np.float64]
    extraction_direction: NDArray[np.float64]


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


class ValidationScene:
    """A PyBullet DIRECT client with the static housing and other parts, the part as a free body
    and the hand, whose palm is held (and moved) by a fixed constraint. One per worker and scene;
    `validate` runs the whole protocol for one grasp."""

    def __init__(
        self,
        hand_urdf: str,
        part: PartSpec,
        boxes: Sequence[BoxObstacle] = (),
        obstacles: Sequence[MeshBody] = (),
        config: ValidationConfig = ValidationConfig(),
    ) -> None:
        self.config, self.part = config, part
        p = pybullet
        with _quiet_c_output():
            self.client = p.connect(p.DIRECT)
        self._p = p
        p.setTimeStep(config.time_step_s, physicsClientId=self.client)
        p.setPhysicsEngineParameter(numSolverIterations=50, physicsClientId=self.client)
        self.environment_ids: list[int] = []
        if boxes:
            self.environment_ids.append(self._add_boxes(boxes))
        self.environment_ids += [self._add_static_mesh(m) for m in obstacles]
        self.part_id = self._add_part(part)
        with _quiet_c_output():
            self.hand_id = p.loadURDF(
                hand_urdf,
                useFixedBase=False,
                flags=p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
                physicsClientId=self.client,
            )
        joints = {}
        for j in range(p.getNumJoints(self.hand_id, physicsClientId=self.client)):
            joints[p.getJointInfo(self.hand_id, j, physicsClientId=self.client)[1].decode()] = j
        self.joint_indices = [joints[n] for n in ALL_JOINT_NAMES]
        self._is_flexion = ["_flex" in n for n in ALL_JOINT_NAMES]
        self._flexion_indices = [
            j for j, f in zip(self.joint_indices, self._is_flexion, strict=True) if f
        ]
        for index in self._flexion_indices:
            p.changeDynamics(
                self.hand_id, index, jointDamping=config.joint_damping, physicsClientId=self.client
            )
        self._limit_self_collision(joints)
        dynamics = p.getDynamicsInfo(self.hand_id, PALM_LINK, physicsClientId=self.client)
        self._palm_T_inertial = se3_from_pybullet(dynamics[3], dynamics[4])
        for body in (*self.environment_ids, self.part_id):
            p.changeDynamics(body, -1, lateralFriction=config.friction, physicsClientId=self.client)
        for link in [PALM_LINK, *self.joint_indices]:
            p.changeDynamics(
                self.hand_id, link, lateralFriction=config.friction, physicsClientId=self.client
            )
        self.constraint = p.createConstraint(
            self.hand_id, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 0],
            physicsClientId=self.client,
        )  # fmt: skip

    # --- building -----------------------------------------------------------------------
    def _limit_self_collision(self, joints: dict[str, int]) -> None:
        """Only the link pairs that can really meet collide (physics_scene.self_collision_pairs,
        as in the trials): the thumb's metacarpal sits inside the palm's thenar region by
        design, and a simulated overlap there would throw the thumb open."""
        p = self._p
        links = {"palm": PALM_LINK}
        for j in range(p.getNumJoints(self.hand_id, physicsClientId=self.client)):
            info = p.getJointInfo(self.hand_id, j, physicsClientId=self.client)
            links[info[12].decode()] = j
        allowed = {frozenset(pair) for pair in self_collision_pairs(links)}
        indices = sorted(links.values())
        for a in indices:
            for b in indices:
                if a < b:
                    p.setCollisionFilterPair(
                        self.hand_id, self.hand_id, a, b, int(frozenset((a, b)) in allowed),
                        physicsClientId=self.client,
                    )  # fmt: skip

    def _add_boxes(self, boxes: Sequence[BoxObstacle]) -> int:
        p = self._p
        poses = [pybullet_from_se3(b.world_T_box) for b in boxes]
        shape = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_BOX] * len(boxes),
            halfExtents=[[s / 2.0 for s in b.size] for b in boxes],
            collisionFramePositions=[pose[0] for pose in poses],
            collisionFrameOrientations=[pose[1] for pose in poses],
            physicsClientId=self.client,
        )
        return p.createMultiBody(
            0.0, shape, -1, [0, 0, 0], [0, 0, 0, 1], physicsClientId=self.client
        )

    def _add_static_mesh(self, body: MeshBody) -> int:
        p = self._p
        shape = p.createCollisionShape(
            p.GEOM_MESH,
            vertices=np.asarray(body.vertices, dtype=np.float64).tolist(),
            indices=np.asarray(body.faces, dtype=np.int32).reshape(-1).tolist(),
            flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
            physicsClientId=self.client,
        )
        position, xyzw = pybullet_from_se3(body.world_T_body)
        body_id = p.createMultiBody(0.0, shape, -1, position, xyzw, physicsClientId=self.client)
        p.changeDynamics(body_id, -1, collisionMargin=0.0, physicsClientId=self.client)
        return body_id

    def _add_part(self, part: PartSpec) -> int:
        """The part as a compound of convex pieces, its inertial frame at the given COM along its
        principal axes."""
        p = self._p
        pieces = convex_pieces(part.target.vertices, part.target.faces)
        with tempfile.TemporaryDirectory() as folder:
            files = []
            for k, piece in enumerate(pieces):
                path = Path(folder, f"piece{k}.obj")
                hull = trimesh.convex.convex_hull(piece)
                path.write_text(
                    "".join(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in hull.vertices)
                    + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in hull.faces)
                )
                files.append(str(path))
            shape = p.createCollisionShapeArray(
                shapeTypes=[p.GEOM_MESH] * len(files),
                fileNames=files,
                physicsClientId=self.client,
            )
        if shape < 0:
            raise RuntimeError("PyBullet refused the part's convex pieces")
        moments, axes = inertia_about_com(
            part.target.vertices, part.target.faces, part.mass, part.com_object
        )
        axes_xyzw = pybullet_from_se3(np.block([[axes, np.zeros((3, 1))], [0, 0, 0, 1]]))[1]
        position, xyzw = pybullet_from_se3(part.target.world_T_body)
        body = p.createMultiBody(
            part.mass,
            shape,
            -1,
            position,
            xyzw,
            baseInertialFramePosition=np.asarray(part.com_object).tolist(),
            baseInertialFrameOrientation=axes_xyzw,
            physicsClientId=self.client,
        )
        p.changeDynamics(
            body, -1, localInertiaDiagonal=moments.tolist(), collisionMargin=0.0,
            physicsClientId=self.client,
        )  # fmt: skip
        self._object_T_inertial = se3_from_pybullet(np.asarray(part.com_object), axes_xyzw)
        return body

    def close(self) -> None:
        try:
            self._p.disconnect(self.client)
        except Exception:  # noqa: BLE001 - already gone
            pass

    # --- state ----------------------------------------------------------------------------
    def _part_pose(self) -> NDArray[np.float64]:
        position, xyzw = self._p.getBasePositionAndOrientation(
            self.part_id, physicsClientId=self.client
        )
        return se3_from_pybullet(position, xyzw) @ invert(self._object_T_inertial)

    def _palm_pose(self) -> NDArray[np.float64]:
        position, xyzw = self._p.getBasePositionAndOrientation(
            self.hand_id, physicsClientId=self.client
        )
        return se3_from_pybullet(position, xyzw) @ invert(self._palm_T_inertial)

    def _hold_palm(self, world_T_palm: NDArray[np.float64]) -> None:
        position, xyzw = pybullet_from_se3(world_T_palm @ self._palm_T_inertial)
        self._p.changeConstraint(
            self.constraint,
            jointChildPivot=position,
            jointChildFrameOrientation=xyzw,
            maxForce=self.config.palm_constraint_force_n,
            physicsClientId=self.client,
        )

    def _set_part_collides_with_environment(self, enabled: bool) -> None:
        for body in self.environment_ids:
            self._p.setCollisionFilterPair(
                self.part_id, body, -1, -1, int(enabled), physicsClientId=self.client
            )

    def _reset(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> None:
        p = self._p
        position, xyzw = pybullet_from_se3(world_T_palm @ self._palm_T_inertial)
        p.resetBasePositionAndOrientation(self.hand_id, position, xyzw, physicsClientId=self.client)
        p.resetBaseVelocity(self.hand_id, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for index, angle in zip(self.joint_indices, contact_q, strict=True):
            p.resetJointState(self.hand_id, index, float(angle), 0.0, physicsClientId=self.client)
        self._drive_fingers(target_q)
        self._hold_palm(world_T_palm)
        self._reset_part()

    def _drive_fingers(self, target_q: NDArray[np.float64]) -> None:
        """The hand's drive (re-applied after every restoreState, which does not keep motor
        settings): with `finger_drive` "tendon", every flexion joint is pulled closed with the
        effort limit (an underactuated finger at its actuator's current limit: equal moment
        arms, equal torques; a free joint curls on to its limit) and thumb yaw and roll are
        position-held; with "position", every joint is position-controlled towards `target_q`
        (17,) rad under the effort limit."""
        p = self._p
        tendon = self.config.finger_drive == "tendon"
        for index, angle, flexion in zip(
            self.joint_indices, target_q, self._is_flexion, strict=True
        ):
            if tendon and flexion:
                p.setJointMotorControl2(
                    self.hand_id, index, p.VELOCITY_CONTROL, force=0.0,
                    physicsClientId=self.client,
                )  # fmt: skip
                continue
            p.setJointMotorControl2(
                self.hand_id,
                index,
                p.POSITION_CONTROL,
                targetPosition=float(angle),
                force=self.config.joint_effort_limit_nm,
                maxVelocity=self.config.joint_max_velocity,
                physicsClientId=self.client,
            )

    def _reset_part(self) -> None:
        p = self._p
        part_position, part_xyzw = pybullet_from_se3(
            self.part.target.world_T_body @ self._object_T_inertial
        )
        p.resetBasePositionAndOrientation(
            self.part_id, part_position, part_xyzw, physicsClientId=self.client
        )
        p.resetBaseVelocity(self.part_id, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        p.setGravity(0, 0, 0, physicsClientId=self.client)

    def _step(self) -> None:
        """One simulation step, with the tendon torques applied first (they last one step)."""
        if self.config.finger_drive == "tendon":
            self._p.setJointMotorControlArray(
                self.hand_id,
                self._flexion_indices,
                self._p.TORQUE_CONTROL,
                forces=[self.config.joint_effort_limit_nm] * len(self._flexion_indices),
                physicsClientId=self.client,
            )
        self._p.stepSimulation(physicsClientId=self.client)

    def _steps(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.config.time_step_s)))

    def _displacement(self, palm_T_part_start: NDArray[np.float64]) -> tuple[float, float]:
        palm_T_part = invert(self._palm_pose()) @ self._part_pose()
        translation = float(np.linalg.norm(palm_T_part[:3, 3] - palm_T_part_start[:3, 3]))
        return translation, rotation_angle_between(palm_T_part, palm_T_part_start)

    # --- the protocol -------------------------------------------------------------------
    def validate(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
    ) -> GraspValidation:
        """Run the six gravity tests and the extraction for the hand at `world_T_palm` (4x4),
        starting at its contact posture `contact_q` (17,) rad and commanded to `target_q` (17,)
        rad (ALL_JOINT_NAMES order)."""
        p, c = self._p, self.config
        palm_T_part_start = invert(world_T_palm) @ self.part.target.world_T_body
        # Gravity tests: the grasp alone holds the part (it does not rest on the housing).
        self._reset(world_T_palm, contact_q, target_q)
        self._set_part_collides_with_environment(False)
        for _ in range(self._steps(c.squeeze_s)):
            self._step()
        squeezed = p.saveState(physicsClientId=self.client)
        holds, translations, rotations = {}, {}, {}
        for name, direction in GRAVITY_DIRECTIONS.items():
            p.restoreState(stateId=squeezed, physicsClientId=self.client)
            self._drive_fingers(target_q)
            self._hold_palm(world_T_palm)
            p.setGravity(*(GRAVITY * np.asarray(direction)), physicsClientId=self.client)
            for _ in range(self._steps(c.gravity_s)):
                self._step()
            translations[name], rotations[name] = self._displacement(palm_T_part_start)
            holds[name] = bool(
                translations[name] < c.max_translation_m and rotations[name] < c.max_rotation_rad
            )
        p.removeState(squeezed, physicsClientId=self.client)
        extracted, travel, translation, rotation = self._extract(
            world_T_palm, contact_q, target_q, palm_T_part_start
        )
        return GraspValidation(
            holds=holds,
            translation_m=translations,
            rotation_rad=rotations,
            extracted=extracted,
            extraction_translation_m=translation,
            extraction_rotation_rad=rotation,
            extraction_travel_m=travel,
        )

    def _extract(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
        palm_T_part_start: NDArray[np.float64],
    ) -> tuple[bool, float, float, float]:
        """The hand pulls the part out along the extraction direction against a constant
        resistance; returns (extracted, part travel m, displacement m, rad)."""
        p, c = self._p, self.config
        direction = np.asarray(self.part.extraction_direction, dtype=np.float64)
        resistance = (-c.resistance_weights * self.part.mass * GRAVITY * direction).tolist()
        self._reset(world_T_palm, contact_q, target_q)
        self._set_part_collides_with_environment(True)

        def step() -> None:
            position = p.getBasePositionAndOrientation(self.part_id, physicsClientId=self.client)[0]
            p.applyExternalForce(
                self.part_id, -1, resistance, position, p.WORLD_FRAME, physicsClientId=self.client
            )
            self._step()

        for _ in range(self._steps(c.squeeze_s)):
            step()
        start = self._part_pose()[:3, 3]
        moves = self._steps(c.extraction_s)
        for k in range(1, moves + 1):
            s = k / moves
            progress = s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)  # minimum-jerk profile
            pose = world_T_palm.copy()
            pose[:3, 3] += progress * c.extraction_distance_m * direction
            self._hold_palm(pose)
            step()
        for _ in range(self._steps(c.squeeze_s)):
            step()
        travel = float((self._part_pose()[:3, 3] - start) @ direction)
        translation, rotation = self._displacement(palm_T_part_start)
        extracted = bool(
            translation < c.max_translation_m
            and rotation < c.max_rotation_rad
            and travel >= c.min_extraction_travel * c.extraction_distance_m
        )
        return extracted, travel, translation, rotation
