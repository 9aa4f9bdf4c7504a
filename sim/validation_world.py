"""The PyBullet world of a grasp validation: the housing and the other parts static, the part a
free body of convex pieces where it is installed, collidable with them, under gravity from the
first step to the last, held by its declared retention; the hand held at the palm by a
constraint and driven by its tendon drives (sim/tendon_drive.py)."""

from __future__ import annotations

import math
import tempfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from sim.convex_parts import convex_pieces
from sim.hand_spec import ALL_JOINT_NAMES
from sim.part_body import inertia_about_com, write_pieces
from sim.physics_scene import (
    PALM_LINK,
    BoxObstacle,
    MeshBody,
    add_static_boxes,
    add_static_mesh,
    pybullet,
    quiet_c_output,
    self_collision_pairs,
)
from sim.retention import Retention
from sim.tendon_drive import TendonHand
from sim.transforms import (
    invert,
    pybullet_from_se3,
    rotation_angle_between,
    se3_from_pybullet,
    transform_points,
)
from sim.validation_types import GRAVITY, HAND_FRICTION, PartSpec, ValidationConfig

# The sleeve's friction as a stick-slip element (a bristle model): stuck, the part is held by a
# stiff spring-damper to an anchor that follows it once the force reaches the friction figure.
STICK_STIFFNESS_N_PER_M = 3000.0
STICK_DAMPING_N_S_PER_M = 15.0
CLIP_DAMPING_RATIO = 0.5  # of the clip spring's critical damping on the part's mass


class ValidationWorld:
    """A PyBullet DIRECT client with the static housing and other parts, the part and the hand,
    whose palm is held (and moved) by a fixed constraint. `_build` recreates the whole world, so
    that what runs next does not depend on what ran before."""

    def __init__(
        self,
        hand_urdf: str,
        part: PartSpec,
        boxes: Sequence[BoxObstacle] = (),
        obstacles: Sequence[MeshBody] = (),
        config: ValidationConfig | None = None,
    ) -> None:
        self.config, self.part = config or ValidationConfig(), part
        self._hand_urdf, self._boxes, self._obstacles = hand_urdf, tuple(boxes), tuple(obstacles)
        self._folder = tempfile.TemporaryDirectory(prefix="atconsole-part-")
        self._piece_files = write_pieces(
            convex_pieces(part.target.vertices, part.target.faces), Path(self._folder.name)
        )
        moments, axes = inertia_about_com(
            part.target.vertices, part.target.faces, part.mass, part.com_object
        )
        self._moments = moments
        self._axes_xyzw = pybullet_from_se3(np.block([[axes, np.zeros((3, 1))], [0, 0, 0, 1]]))[1]
        self._object_T_inertial = se3_from_pybullet(np.asarray(part.com_object), self._axes_xyzw)
        self._direction = np.asarray(part.extraction_direction, dtype=np.float64)
        self._installed = part.target.world_T_body[:3, 3] @ self._direction
        p = pybullet
        with quiet_c_output():
            self.client = p.connect(p.DIRECT)
        self._p = p
        self.extra_resistance_n = 0.0  # constant force opposing the extraction (N)
        self.retention_active = True
        self._build()

    def _build(self, mass_scale: float = 1.0, friction_scale: float = 1.0) -> None:
        """(Re)create the whole world: an empty simulation, then housing, part, hand; the part's
        mass and the friction pairs scaled (the robustness runs' perturbations)."""
        p, config = self._p, self.config
        p.resetSimulation(physicsClientId=self.client)
        p.setTimeStep(config.time_step_s, physicsClientId=self.client)
        p.setPhysicsEngineParameter(
            numSolverIterations=config.solver_iterations, physicsClientId=self.client
        )
        p.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=self.client)
        self.environment_ids: list[int] = []
        if self._boxes:
            self.environment_ids.extend(add_static_boxes(self.client, self._boxes))
        self.environment_ids += [add_static_mesh(self.client, m) for m in self._obstacles]
        self.mass = self.part.mass * mass_scale
        self.part_id = self._add_part(self.mass)
        with quiet_c_output():
            self.hand_id = p.loadURDF(
                self._hand_urdf,
                useFixedBase=False,
                flags=p.URDF_USE_SELF_COLLISION | p.URDF_USE_SELF_COLLISION_EXCLUDE_PARENT,
                physicsClientId=self.client,
            )
        joints = {}
        for j in range(p.getNumJoints(self.hand_id, physicsClientId=self.client)):
            joints[p.getJointInfo(self.hand_id, j, physicsClientId=self.client)[1].decode()] = j
        self.joint_indices = [joints[n] for n in ALL_JOINT_NAMES]
        self._limit_self_collision()
        self.hand = TendonHand(p, self.client, self.hand_id, self.joint_indices, config.drive)
        self.hand.setup()
        dynamics = p.getDynamicsInfo(self.hand_id, PALM_LINK, physicsClientId=self.client)
        self._palm_T_inertial = se3_from_pybullet(dynamics[3], dynamics[4])
        # Bullet multiplies the two coefficients of a pair: the hand's are 1.0, so the part's
        # coefficient is the hand-part pair; the housing's make the part-housing pair the same.
        part_mu = config.friction * friction_scale
        p.changeDynamics(self.part_id, -1, lateralFriction=part_mu, physicsClientId=self.client)
        for body in self.environment_ids:
            p.changeDynamics(body, -1, lateralFriction=1.0, physicsClientId=self.client)
        for link in [PALM_LINK, *self.joint_indices]:
            p.changeDynamics(
                self.hand_id, link, lateralFriction=HAND_FRICTION, physicsClientId=self.client
            )
        self.constraint = p.createConstraint(
            self.hand_id, -1, -1, -1, p.JOINT_FIXED, [0, 0, 0], [0, 0, 0], [0, 0, 0],
            physicsClientId=self.client,
        )  # fmt: skip
        self.extra_resistance_n, self.retention_active = 0.0, True
        self.retention_state: tuple[bool, float] = (False, 0.0)  # clip released, sleeve anchor m

    # --- building -----------------------------------------------------------------------
    def _limit_self_collision(self) -> None:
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

    def _add_part(self, mass: float) -> int:
        """The part as a compound of its convex pieces, its inertial frame at the given COM
        along its principal axes, where it is installed."""
        p = self._p
        shape = p.createCollisionShapeArray(
            shapeTypes=[p.GEOM_MESH] * len(self._piece_files),
            fileNames=self._piece_files,
            physicsClientId=self.client,
        )
        if shape < 0:
            raise RuntimeError("PyBullet refused the part's convex pieces")
        position, xyzw = pybullet_from_se3(self.part.target.world_T_body)
        body: int = p.createMultiBody(
            mass,
            shape,
            -1,
            position,
            xyzw,
            baseInertialFramePosition=np.asarray(self.part.com_object).tolist(),
            baseInertialFrameOrientation=self._axes_xyzw,
            physicsClientId=self.client,
        )
        moments = self._moments * (mass / self.part.mass)
        p.changeDynamics(
            body, -1, localInertiaDiagonal=moments.tolist(), collisionMargin=0.0,
            physicsClientId=self.client,
        )  # fmt: skip
        return body

    def close(self) -> None:
        try:
            self._p.disconnect(self.client)
        except Exception:  # noqa: BLE001 - already gone
            pass
        self._folder.cleanup()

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

    def travel(self) -> float:
        """The part's travel (m) along the extraction direction from where it is installed."""
        return float(self._part_pose()[:3, 3] @ self._direction - self._installed)

    def _hold_palm(self, world_T_palm: NDArray[np.float64]) -> None:
        position, xyzw = pybullet_from_se3(world_T_palm @ self._palm_T_inertial)
        self._p.changeConstraint(
            self.constraint,
            jointChildPivot=position,
            jointChildFrameOrientation=xyzw,
            maxForce=self.config.palm_constraint_force_n,
            physicsClientId=self.client,
        )

    def _reset(
        self,
        world_T_palm: NDArray[np.float64],
        contact_q: NDArray[np.float64],
        target_q: NDArray[np.float64],
        grip: float,
    ) -> None:
        """Hand at `world_T_palm` in the contact posture, commanded to `target_q` at `grip`."""
        p = self._p
        position, xyzw = pybullet_from_se3(world_T_palm @ self._palm_T_inertial)
        p.resetBasePositionAndOrientation(self.hand_id, position, xyzw, physicsClientId=self.client)
        p.resetBaseVelocity(self.hand_id, [0, 0, 0], [0, 0, 0], physicsClientId=self.client)
        for index, angle in zip(self.joint_indices, contact_q, strict=True):
            p.resetJointState(self.hand_id, index, float(angle), 0.0, physicsClientId=self.client)
        self.hand.command(target_q, grip)
        self._hold_palm(world_T_palm)

    def _step(self) -> None:
        """One step: the drives' torques, the retention and extra resistance, then the solver."""
        self.hand.apply()
        self._apply_part_forces()
        self._p.stepSimulation(physicsClientId=self.client)

    def _apply_part_forces(self) -> None:
        retention = self.part.retention
        force = self.extra_resistance_n
        if retention is not None and self.retention_active:
            force += self._retention_force(retention)
        if force == 0.0:
            return
        if retention is not None and retention.points_object:
            points = transform_points(self._part_pose(), np.asarray(retention.points_object))
        else:
            points = transform_points(self._part_pose(), self.part.com_object)
        share = (-force / len(points) * self._direction).tolist()
        for point in points:
            self._p.applyExternalForce(
                self.part_id, -1, share, point.tolist(), self._p.WORLD_FRAME,
                physicsClientId=self.client,
            )  # fmt: skip

    def _retention_force(self, retention: Retention) -> float:
        """The force (N) the fixture opposes the extraction with now (negative: pulls it out);
        updates the clip's and the sleeve's state."""
        released, anchor = self.retention_state
        travel = self.travel()
        if retention.kind == "sleeve_friction" and travel < retention.release_m:
            velocity = self._p.getBaseVelocity(self.part_id, physicsClientId=self.client)[0]
            speed = float(np.asarray(velocity) @ self._direction)
            force = STICK_STIFFNESS_N_PER_M * (travel - anchor) + STICK_DAMPING_N_S_PER_M * speed
            if abs(force) > retention.force_n:  # slipping: the anchor follows the part
                force = float(np.sign(force)) * retention.force_n
                anchor = travel - force / STICK_STIFFNESS_N_PER_M
            self.retention_state = (released, anchor)
            return force
        if retention.kind == "clip" and not released:
            if travel >= retention.release_m:
                self.retention_state = (True, anchor)  # broken out: the clips let go
                return 0.0
            if travel <= 0.0:
                return 0.0
            stiffness = retention.force_n / retention.release_m
            velocity = self._p.getBaseVelocity(self.part_id, physicsClientId=self.client)[0]
            speed = float(np.asarray(velocity) @ self._direction)
            damping = CLIP_DAMPING_RATIO * 2.0 * math.sqrt(stiffness * self.mass)
            return float(np.clip(stiffness * travel + damping * speed, 0.0, retention.force_n))
        return 0.0

    def _steps(self, seconds: float) -> int:
        return max(1, int(round(seconds / self.config.time_step_s)))

    def _displacement(self, palm_T_part_start: NDArray[np.float64]) -> tuple[float, float]:
        palm_T_part = invert(self._palm_pose()) @ self._part_pose()
        translation = float(np.linalg.norm(palm_T_part[:3, 3] - palm_T_part_start[:3, 3]))
        return translation, rotation_angle_between(palm_T_part, palm_T_part_start)
