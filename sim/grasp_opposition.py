"""Whether a closed grasp opposes: the thumb or the palm presses against the fingers from the
other side of the part's section; how enveloping it is; the approach direction it comes from.

A contact's normal is the part's outward surface normal at the point closest to the touching
link (object frame). Two contacts oppose when their normals are at least
`OPPOSITION_ANGLE_RAD` apart: their pushes have components against each other across the part,
so a squeeze closes on it instead of pushing it away (a hand that touches the part from one side
only, or with the fingers on two neighbouring faces, pushes it out of the hand). Only the thumb
and the palm can be the counter-side of the four fingers (index to pinky): the fingers curl
towards the palm and the thumb opposes them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sim.physics_scene import GraspScene, pybullet

if TYPE_CHECKING:
    from sim.grasp_trial_types import GraspTrialResult

OPPOSITION_ANGLE_RAD = math.radians(120.0)
_OPPOSITION_COS = math.cos(OPPOSITION_ANGLE_RAD)
COUNTER_SIDE = ("palm", "thumb_proximal", "thumb_middle", "thumb_distal")
# Links whose contact makes a grasp enveloping rather than a fingertip pinch: the palm and the
# phalanges before the fingertips (a fingertip grasp is pushed out by equal tendon torques).
_ENVELOPING_WEIGHT = {"palm": 2.0, "proximal": 1.0, "middle": 1.0, "distal": 0.5}
# Approach directions this far apart (rad) are different approaches of a set.
APPROACH_SEPARATION_RAD = math.radians(30.0)


def contact_normal(scene: GraspScene, link: int, max_distance: float) -> NDArray[np.float64] | None:
    """Unit outward normal (3,) world frame of the part at its point closest to hand link
    `link` (PyBullet's normal on B points from B towards A, the link); None if nothing is
    within `max_distance` m."""
    points = pybullet.getClosestPoints(
        scene.hand_id, scene.object_id, max_distance, linkIndexA=link, physicsClientId=scene.client
    )
    if not points:
        return None
    closest = min(points, key=lambda c: c[8])
    normal = np.asarray(closest[7], dtype=np.float64)
    norm = float(np.linalg.norm(normal))
    return normal / norm if norm > 1e-12 else None


def is_counter_side(link: str) -> bool:
    return link in COUNTER_SIDE


def is_finger(link: str) -> bool:
    return not is_counter_side(link)


def opposition_cosine(
    links: Sequence[str], normals: NDArray[np.float64] | Sequence[Sequence[float]]
) -> float:
    """The smallest cosine between the normal of a thumb or palm contact and that of a finger
    contact (links and normals (N, 3) in the same order); 1.0 when one side has no contact."""
    n = np.asarray(normals, dtype=np.float64).reshape(-1, 3)
    counter = [i for i, link in enumerate(links) if is_counter_side(link)]
    fingers = [i for i, link in enumerate(links) if is_finger(link)]
    if not counter or not fingers or len(n) != len(links):
        return 1.0
    return float(np.min(n[counter] @ n[fingers].T))


def opposes(trial: GraspTrialResult) -> bool:
    """The thumb or the palm and a finger touch the part on sides at least
    OPPOSITION_ANGLE_RAD apart (see the module docstring)."""
    return opposition_cosine(trial.contact_links, trial.contact_normals) <= _OPPOSITION_COS + 1e-9


def envelopment(trial: GraspTrialResult) -> float:
    """How much of the hand holds the part: palm contact 2, each proximal or middle phalanx 1,
    each fingertip 0.5 (higher = more enveloping)."""
    return sum(_ENVELOPING_WEIGHT[link.rsplit("_", 1)[-1]] for link in trial.contact_links)


def approach_direction(object_T_palm: NDArray[np.float64]) -> NDArray[np.float64]:
    """The palm normal (3,), object frame: the direction the hand approaches along."""
    return np.asarray(object_T_palm, dtype=np.float64)[:3, 2]


def approach_angle(a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    """Angle (rad) between the approach directions of two palm poses (4x4)."""
    cosine = float(np.clip(approach_direction(a) @ approach_direction(b), -1.0, 1.0))
    return math.acos(cosine)


def approach_clusters(
    poses: Sequence[NDArray[np.float64]], separation: float = APPROACH_SEPARATION_RAD
) -> list[int]:
    """Cluster label of each palm pose (4x4): greedily, in the given order (best first), a pose
    joins the first cluster whose founding pose approaches within `separation` rad of it, else
    founds a new one. Labels count from 0 in order of foundation."""
    founders: list[NDArray[np.float64]] = []
    labels = []
    for pose in poses:
        for k, founder in enumerate(founders):
            if approach_angle(pose, founder) < separation:
                labels.append(k)
                break
        else:
            labels.append(len(founders))
            founders.append(pose)
    return labels
