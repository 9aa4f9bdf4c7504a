"""The approach of a grasp: the pre-grasp pose (a stand-off along the palm normal) and the sweep
that checks the straight path from it to the grasp pose is free for the hand and the wrist."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.physics_scene import GraspScene


@dataclass(frozen=True)
class ApproachConfig:
    """`standoff_m`: distance (m) of the pre-grasp pose behind the grasp pose, along the palm
    normal; `sweep_step_m`: spacing of the poses checked on the way (m, below the 12 mm
    thinnest phalanx); `object_tolerance_m`: overlap with the part accepted at the last poses
    (the pre-check's own tolerance at the grasp pose)."""

    standoff_m: float = 0.05
    sweep_step_m: float = 0.005
    object_tolerance_m: float = 0.0005


def pregrasp_pose(world_T_palm: NDArray[np.float64], standoff_m: float) -> NDArray[np.float64]:
    """The palm pose `standoff_m` m back along its own normal (palm +z points at the part)."""
    pose = np.array(world_T_palm, dtype=np.float64, copy=True)
    pose[:3, 3] -= standoff_m * pose[:3, 2]
    return pose


def approach_is_clear(
    scene: GraspScene, world_T_palm: NDArray[np.float64], config: ApproachConfig
) -> bool:
    """Whether the pre-shaped hand (in its current joint posture) and the wrist can move in a
    straight line from the pre-grasp pose to `world_T_palm` without touching the housing or the
    other parts, and without the hand overlapping the part before it arrives. Leaves the hand at
    `world_T_palm` and the wrist parked."""
    count = max(1, int(np.ceil(config.standoff_m / config.sweep_step_m)))
    clear = True
    for offset in np.linspace(config.standoff_m, 0.0, count + 1):
        pose = pregrasp_pose(world_T_palm, float(offset))
        scene.set_palm_pose(pose)
        scene.set_wrist_pose(pose)
        if (
            scene.touches_environment()
            or scene.wrist_touches_environment()
            or scene.object_overlap() > config.object_tolerance_m
        ):
            clear = False
            break
    scene.set_wrist_pose(None)
    scene.set_palm_pose(world_T_palm)
    return clear
