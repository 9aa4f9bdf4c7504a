"""The teleoperation guard: would these arm joints and hand pulses put an arm or hand link inside
the housing or below the floor? The arm collision world of sim/arm_collision.py, in the cell
world, carrying the hand URDF (the model the ATs were generated with).

The fingers are posed as the pulses would move an unobstructed hand, except that a finger whose
unobstructed posture runs into one of the appliance's parts stops where it first touches it
(found by bisection on its stroke): a closing hand wraps the part it grasps, it does not reach
through it into the housing behind. The wrap after first contact is not modelled.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from sim.appliance import Appliance
from sim.arm_chain import ARM_ROOT_LINK
from sim.arm_collision import ArmCollisionWorld, CarriedHand
from sim.finger_coupling import free_flexion
from sim.grasp_command import joints_from_pulses
from sim.hand_spec import ACTUATORS, FINGERS, FLEX_PULSE_MAX
from sim.physics_scene import BoxObstacle, MeshBody
from sim.scene_spec import appliance_scene_specs, default_hand_urdf

OPEN_HAND = tuple(a.pulse_min for a in ACTUATORS)
CLOSED_HAND = tuple(a.pulse_max for a in ACTUATORS)
_FLEX_ACTUATOR = {a.finger: i for i, a in enumerate(ACTUATORS) if a.joint is None}
STROKE_BISECTIONS = 8  # a finger stopped by a part is placed within 1/256 of its stroke


class ArmWorkspaceGuard:
    """`violation(arm_q, hand_pulses)` -> None when clear, else what touches what. Poses in the
    cell world: `world_T_base` (the torso link), `world_T_appliance` and the appliance's housing
    `panels` ((size, appliance_T_panel) pairs) and `parts` (meshes, appliance frame: what stops
    a closing finger), the hand (`hand_urdf`, default the shipped one) mounted at
    `tool0_T_palm`, `floor_z` m. Thread-safe (one PyBullet client behind a lock);
    `close()` frees it."""

    def __init__(
        self,
        arm_urdf: str,
        world_T_base: ArrayLike,
        world_T_appliance: ArrayLike,
        panels: Sequence[BoxObstacle],
        tool0_T_palm: ArrayLike,
        floor_z: float = 0.0,
        clearance_m: float = 0.0,
        hand_urdf: str | None = None,
        parts: Sequence[MeshBody] = (),
    ) -> None:
        world_T_appliance = np.asarray(world_T_appliance, dtype=np.float64)
        boxes = [BoxObstacle(b.size, world_T_appliance @ b.world_T_box) for b in panels]
        blockers = [
            MeshBody(m.vertices, m.faces, world_T_appliance @ m.world_T_body) for m in parts
        ]
        hand = CarriedHand(
            hand_urdf or default_hand_urdf(), np.asarray(tool0_T_palm, dtype=np.float64)
        )
        self._world = ArmCollisionWorld(
            arm_urdf,
            world_T_base,
            boxes,
            clearance_m=clearance_m,
            skip_links=(ARM_ROOT_LINK,),  # the torso column stands on the floor and never moves
            hand=hand,
            floor_z=floor_z,
            hand_blockers=blockers,
        )
        self._lock = threading.Lock()

    @classmethod
    def for_appliance(
        cls,
        arm_urdf: str,
        world_T_base: ArrayLike,
        world_T_appliance: ArrayLike,
        appliance: Appliance,
        tool0_T_palm: ArrayLike,
        floor_z: float = 0.0,
    ) -> ArmWorkspaceGuard:
        """The guard of `appliance` as a cell places it: its housing panels, and its parts as
        what stops a closing finger."""
        panels = [BoxObstacle(p.size, p.appliance_T_panel) for p in appliance.panels]
        parts = [spec.target for spec in appliance_scene_specs(appliance)]
        return cls(arm_urdf, world_T_base, world_T_appliance, panels, tool0_T_palm,
                   floor_z=floor_z, parts=parts)  # fmt: skip

    def violation(self, arm_q: ArrayLike, hand_pulses: Sequence[float] | None = None) -> str | None:
        """None if the arm at `arm_q` (7,) rad with the hand at `hand_pulses` (7, eq. 3; the
        fingers' unobstructed posture) is clear, else the deepest contact described. Unknown
        pulses (None): the hand is checked both fully open and fully closed."""
        postures: list[Sequence[float]] = (
            [OPEN_HAND, CLOSED_HAND] if hand_pulses is None else [hand_pulses]
        )
        with self._lock:
            for pulses in postures:
                joints = self._stopped_by_parts(arm_q, pulses)
                contact = self._world.first_contact(arm_q, joints)
                if contact is not None:
                    return contact.describe()
        return None

    def _stopped_by_parts(self, arm_q: ArrayLike, pulses: Sequence[float]) -> dict[str, float]:
        """The hand's joints at `pulses`, each finger stopped where it first touches a part."""
        joints = joints_from_pulses(pulses)
        world = self._world
        world.set_joints(arm_q, joints)
        touched = world.hand_links_on_blockers()
        for finger in FINGERS:
            if not touched.intersection(finger.link_names):
                continue
            pulse = min(max(float(pulses[_FLEX_ACTUATOR[finger.name]]), 0.0), FLEX_PULSE_MAX)
            low, high = 0.0, pulse / FLEX_PULSE_MAX
            for _ in range(STROKE_BISECTIONS):
                middle = (low + high) / 2.0
                q = free_flexion(middle, finger.flex_limits)
                world.set_hand_joints(dict(zip(finger.flex_joint_names, q, strict=True)))
                if world.hand_links_on_blockers(finger.link_names):
                    high = middle
                else:
                    low = middle
            q = free_flexion(low, finger.flex_limits)
            update = dict(zip(finger.flex_joint_names, q, strict=True))
            world.set_hand_joints(update)
            joints.update(update)
        return joints

    def __call__(self, arm_q: ArrayLike, hand_pulses: Sequence[float] | None = None) -> str | None:
        return self.violation(arm_q, hand_pulses)

    def close(self) -> None:
        with self._lock:
            self._world.close()


__all__ = ["CLOSED_HAND", "OPEN_HAND", "ArmWorkspaceGuard"]
