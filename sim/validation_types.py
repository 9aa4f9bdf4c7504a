"""Types of the dynamic validation: its parameters, the free part and what a run showed."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from sim.physics_scene import MeshBody


GRAVITY = 9.81  # m/s^2
CHECK_EVERY_STEPS = 8  # how often a test checks whether the part is still held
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
    - `retry_preloads_rad`: lighter preloads a grasp that did not extract is validated with
      again (it keeps the commanded posture that did best). PyBullet's position motors press
      in proportion to the overshoot until they reach the effort limit, so the preload sets the
      squeeze: 0.25 rad holds the 0.32 kg capacitor but pushes an unbalanced pinch of a
      board (four fingers against the thumb) 1-3 cm out of place; 0.1 rad holds the board.
    - `friction`: Coulomb friction coefficient of hand, part and housing.
    - `solver_iterations`: PyBullet's constraint solver iterations per step. Its position motors
      are velocity constraints: with the default 50 a blocked finger presses with a small
      fraction of its effort limit (about 1 N at a fingertip for 2 N m). 300 is not fully
      converged: on A's 13 candidates that survive the squeeze, 600 and 1000 iterations agree on
      every outcome, while 300 finds 7 of their 8 extracting grasps (and no other) and differs
      in directions held on 4 that do not extract (docs/grasp_validation.md).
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
    retry_preloads_rad: tuple[float, ...] = (0.1,)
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
    position_gain: float = 0.1  # of PyBullet's position motors
    solver_iterations: int = 300


@dataclass(frozen=True)
class GraspValidation:
    """What the simulation showed: per gravity direction (keys of GRAVITY_DIRECTIONS) whether the
    part stayed in the hand and how far it moved relative to the palm (m, rad); the extraction's
    success, the part's displacement relative to the palm and its travel along the extraction
    direction (m); how far the squeeze moved the part from the AT's pose (`settle_*`, m and rad);
    `robustness` in [0, 1] = (directions held / 6 + extracted) / 2."""

    holds: dict[str, bool]
    translation_m: dict[str, float]
    rotation_rad: dict[str, float]
    extracted: bool
    extraction_translation_m: float
    extraction_rotation_rad: float
    extraction_travel_m: float
    settle_translation_m: float = 0.0
    settle_rotation_rad: float = 0.0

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
