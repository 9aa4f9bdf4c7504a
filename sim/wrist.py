"""The wrist behind the hand, as cylinders in the palm frame, for the grasp trials' collisions.

By default only the flange adapter and tool flange (DEFAULT_WRIST); `arm_wrist` adds the arm's
links T and B for a given hand mounting (`atconsole generate --cell`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.hand_spec import PALM
from sim.transforms import invert, se3

# The wrist behind the hand: the flange adapter and the tool flange (r = 3 cm, 2 cm along
# the tool axis, palm -y, through the middle of the palm's thickness). The links beyond it move
# with the arm's posture; they are the arm's own collision check, not the grasp's.
WRIST_RADIUS = 0.03  # m
WRIST_LENGTH = 0.02  # m
PALM_T_WRIST = se3(
    [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]],  # cylinder z along palm -y
    [0.0, -PALM.length / 2.0 - WRIST_LENGTH / 2.0, -PALM.thickness / 2.0],
)


@dataclass(frozen=True)
class WristCylinder:
    """One cylinder of the wrist behind the hand: `radius`, `length` (m) and its centre's pose
    `palm_T_cylinder` (4x4, cylinder axis = its z) in the palm frame."""

    radius: float
    length: float
    palm_T_cylinder: NDArray[np.float64]


DEFAULT_WRIST: tuple[WristCylinder, ...] = (
    WristCylinder(WRIST_RADIUS, WRIST_LENGTH, PALM_T_WRIST),
)
"""The wrist generation checks by default: the flange behind the default mounting."""


def arm_wrist(tool0_T_palm: NDArray[np.float64]) -> tuple[WristCylinder, ...]:
    """The wrist behind a hand mounted at `tool0_T_palm` (4x4): the flange (as in DEFAULT_WRIST,
    across the adapter plate) and the arm's links T (tool face to joint T) and B (joint T to
    joint B) at their collision radii, along the tool axis. These are fixed by the palm pose
    whatever the arm's posture, but for link B's far end, which joint T turns on a 15 mm circle
    about the axis (drawn here on the axis)."""
    # Imported here: sim.arm_urdf imports the arm drivers' limits, whose package imports this.
    from sim.arm_chain import ARM_LINKS, TOOL0_XYZ
    from sim.arm_urdf import TOOL0_HAND_GAP

    palm_T_tool0 = invert(np.asarray(tool0_T_palm, dtype=np.float64))
    link_t = float(np.linalg.norm(TOOL0_XYZ))
    link_b = float(ARM_LINKS[6].xyz[0])  # joint T to joint B along the tool axis
    spans = (  # (radius, tool0 z of the near end, of the far end) m
        (WRIST_RADIUS, TOOL0_HAND_GAP, TOOL0_HAND_GAP - WRIST_LENGTH),
        (ARM_LINKS[6].radius, 0.0, -link_t),
        (ARM_LINKS[5].radius, -link_t, -link_t - link_b),
    )
    return tuple(
        WristCylinder(radius, near - far, palm_T_tool0 @ se3(None, [0.0, 0.0, (near + far) / 2.0]))
        for radius, near, far in spans
    )
