"""The teleoperation guard: would these joint angles put an arm link or the palm inside the
housing or below the floor? The arm collision world of sim/arm_collision.py, in the cell world."""

from __future__ import annotations

import threading
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from sim.arm_chain import ARM_ROOT_LINK
from sim.arm_collision import ArmCollisionWorld, ToolBox
from sim.hand_spec import PALM
from sim.physics_scene import BoxObstacle
from sim.transforms import se3

PALM_BOX_NAME = "palm"


def palm_box(tool0_T_palm: ArrayLike) -> ToolBox:
    """The palm (sim.hand_spec.PALM, palmar face at palm z = 0) as a box carried by tool0."""
    palm_T_centre = se3(translation=[0.0, 0.0, -PALM.thickness / 2.0])
    return ToolBox(
        PALM_BOX_NAME,
        (PALM.width, PALM.length, PALM.thickness),
        np.asarray(tool0_T_palm, dtype=np.float64) @ palm_T_centre,
    )


class ArmWorkspaceGuard:
    """`violation(arm_q)` -> None when clear, else what touches what. Poses in the cell world:
    `world_T_base` (the torso link), `world_T_appliance` and the appliance's housing `panels`
    ((size, appliance_T_panel) pairs), `floor_z` m. Thread-safe (one PyBullet client behind a
    lock); `close()` frees it."""

    def __init__(
        self,
        arm_urdf: str,
        world_T_base: ArrayLike,
        world_T_appliance: ArrayLike,
        panels: Sequence[BoxObstacle],
        tool0_T_palm: ArrayLike,
        floor_z: float = 0.0,
        clearance_m: float = 0.0,
    ) -> None:
        world_T_appliance = np.asarray(world_T_appliance, dtype=np.float64)
        boxes = [BoxObstacle(b.size, world_T_appliance @ b.world_T_box) for b in panels]
        self._world = ArmCollisionWorld(
            arm_urdf,
            world_T_base,
            boxes,
            clearance_m=clearance_m,
            skip_links=(ARM_ROOT_LINK,),  # the torso column stands on the floor and never moves
            tool_boxes=(palm_box(tool0_T_palm),),
            floor_z=floor_z,
        )
        self._lock = threading.Lock()

    def violation(self, arm_q: ArrayLike) -> str | None:
        """None if the arm at `arm_q` (7,) rad is clear, else the deepest contact described."""
        with self._lock:
            contact = self._world.first_contact(arm_q)
        return None if contact is None else contact.describe()

    def __call__(self, arm_q: ArrayLike) -> str | None:
        return self.violation(arm_q)

    def close(self) -> None:
        with self._lock:
            self._world.close()


__all__ = ["PALM_BOX_NAME", "ArmWorkspaceGuard", "palm_box"]
