"""The types of a grasp trial: its tolerances, its rejection reasons and its result."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sim.approach import ApproachConfig

REJECT_HOUSING = "housing"
REJECT_OBJECT = "object"
REJECT_SELF = "self"
REJECT_APPROACH = "approach"  # the straight approach from the pre-grasp pose collides
REJECTION_REASONS = (REJECT_HOUSING, REJECT_OBJECT, REJECT_SELF, REJECT_APPROACH)


@dataclass(frozen=True)
class TrialConfig:
    """Tolerances of a trial, all in m.

    - `palm_gap`: the palmar face is placed this far off the sampled surface point.
    - `penetration_tolerance`: overlap accepted as resting contact while closing; a step that
      overlaps deeper is a collision and is bisected back.
    - `max_step_travel`: bound on how far any point of a finger moves per closing step (below the
      12 mm thinnest phalanx: a link cannot cross a surface, however thin, without overlapping it).
    - `bisection_steps`: halvings of a colliding step (final resolution max_step_travel / 2^n,
      62.5 µm: a finger stopped by the bisection is within 0.2 mm of what stopped it).
    - `contact_distance`: a link closer than this to the object is in contact with it (true
      distances: mesh collision margins are zero, sim/physics_scene.py).
    - `surround_distance`: a link closer than this to the object (but not in contact) surrounds
      it; contact and surrounding links give the representative points P of eq. (1).
    - `precheck_object_tolerance`: the open hand may overlap the object this much before the
      pose counts as starting in collision.
    - `max_approach_backoff`: how far the open hand may be backed off along the palm normal to
      clear the object before the sample is given up (approach_until_free).
    """

    palm_gap: float = 0.0001
    penetration_tolerance: float = 0.0002
    max_step_travel: float = 0.008
    bisection_steps: int = 7
    contact_distance: float = 0.0002
    surround_distance: float = 0.015
    precheck_object_tolerance: float = 0.0005
    max_approach_backoff: float = 0.04
    approach: ApproachConfig = field(default_factory=ApproachConfig)


@dataclass(frozen=True)
class GraspTrialResult:
    """A closed and evaluated grasp. Poses are 4x4 (object frame), points (N, 3) m object frame."""

    index: int
    object_T_palm: NDArray[np.float64]
    actuation: tuple[int, ...]  # the 7 pulses of eq. (3) of the contact posture
    joint_positions: NDArray[np.float64]  # (17,) rad, ALL_JOINT_NAMES order: contact posture
    contact_links: tuple[str, ...]
    surrounding_links: tuple[str, ...]
    points: NDArray[np.float64]
    caging: bool
    d_h: float  # m; nan when the points span no volume
    max_penetration: float  # m, deepest overlap of the hand with anything at grasp completion
    preshape_actuation: tuple[int, ...] = (0, 0, 0, 0, 0, 0, 0)  # pulses of the approach pre-shape
    fingers_without_contact: tuple[str, ...] = ()  # fingers none of whose phalanges touch the part
    # (len(contact_links), 3): the part's outward unit normal (object frame) at each contact
    contact_normals: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))
