"""The wrist bound of benchmarks/cell_placement.py: a reachability check that holds wherever the
robot stands.

Given the palm pose, the tool0 pose is fixed (the cell's hand mounting) and so are links T and B
of the arm up to the angle of joint T (the B joint lies 0.198 m behind tool0 on the tool axis,
15 mm off it, at an angle set by joint T). They are placed for every T angle in its range (37
samples) at every approach sample and checked against the housing and the parts like the arm
itself. An AT for which no T angle clears them at some approach sample is unreachable wherever
the robot stands.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from mapping.arm_kinematics import ArmKinematics
from mapping.reachability import shrink_limits
from operator_ui.cell import CellLayout
from sim.affordance_template import AffordanceTemplate
from sim.arm_chain import ARM_LINKS
from sim.arm_collision import ArmCollisionWorld
from sim.arm_limits import SDA5F_LIMITS
from sim.scene_spec import SceneSpec
from sim.transforms import invert

WRIST_LINKS = ("link_6_b", "link_7_t", "tool0")
"""The links fixed by the tool0 pose up to the angle of joint T (and the flange on tool0)."""
T_ANGLES = 37
"""Angles of joint T sampled over its range less the 5 deg margins (2.5 mm apart on the 15 mm
circle joint B's origin runs on about the tool axis)."""


def _approach_poses(template: AffordanceTemplate, step_m: float) -> list[np.ndarray]:
    """Object-frame palm poses of the approach, pre-grasp to grasp, every `step_m`."""
    pregrasp = template.approach.object_T_pregrasp
    grasp = template.object_T_palm
    length = float(np.linalg.norm(grasp[:3, 3] - pregrasp[:3, 3]))
    count = max(1, math.ceil(length / step_m))
    poses = []
    for k in range(count + 1):
        pose = pregrasp.copy()
        pose[:3, 3] = (1.0 - k / count) * pregrasp[:3, 3] + k / count * grasp[:3, 3]
        poses.append(pose if k < count else grasp)
    return poses


class WristBound:
    """Links B and T (and the flange) placed from a palm pose, per T angle, in a component's
    scene (appliance frame): the arm base is put wherever makes tool0 land on the pose."""

    def __init__(self, spec: SceneSpec, cell: CellLayout, step_m: float = 0.01) -> None:
        skip = [link.link_name for link in ARM_LINKS if link.link_name not in WRIST_LINKS]
        parts = [(f"{spec.component} (the grasped part)", spec.target)]
        parts += [(f"{i + 1} of the other parts", b) for i, b in enumerate(spec.obstacles)]
        self.world = ArmCollisionWorld(
            str(cell.arm_urdf_path), np.eye(4), spec.boxes, parts,
            skip_links=["torso_link_b1", *skip],
        )  # fmt: skip
        self.spec = spec
        self.step_m = step_m
        self.palm_T_tool0 = invert(cell.tool0_T_palm)
        self.fk = ArmKinematics()
        limits = shrink_limits(SDA5F_LIMITS, math.radians(5.0))
        self.t_angles = np.linspace(limits.lower[6], limits.upper[6], T_ANGLES)

    def clearance(self, appliance_T_palm: np.ndarray) -> tuple[float, str]:
        """The best clearance (m, negative = depth) of the wrist links over the T angles, and
        what the deepest contact is at the best angle ("" when clear)."""
        best, what = -np.inf, ""
        appliance_T_tool0 = appliance_T_palm @ self.palm_T_tool0
        for angle in self.t_angles:
            q = np.zeros(7)
            q[6] = angle
            base = appliance_T_tool0 @ invert(self.fk.forward(q))
            self.world.set_base_pose(base)
            contact = self.world.first_contact(q)
            if contact is None:
                return 0.0, ""
            if contact.distance > best:
                best, what = contact.distance, contact.describe()
        return best, what

    def check(self, template: AffordanceTemplate) -> dict[str, Any]:
        """The worst approach sample's best clearance: {blocked, wrist_clearance_mm, at_mm,
        contact}."""
        object_poses = _approach_poses(template, self.step_m)
        worst = (np.inf, "", 0.0)
        length = float(np.linalg.norm(object_poses[-1][:3, 3] - object_poses[0][:3, 3]))
        for k, pose in enumerate(object_poses):
            distance, what = self.clearance(self.spec.target.world_T_body @ pose)
            if distance < worst[0]:
                worst = (distance, what, k / (len(object_poses) - 1) * length)
        blocked = worst[0] < 0.0
        return {
            "blocked": blocked,
            "wrist_clearance_mm": round(worst[0] * 1e3, 1),
            "at_mm_of_approach": round(worst[2] * 1e3),
            "contact": worst[1],
        }

    def close(self) -> None:
        self.world.close()
