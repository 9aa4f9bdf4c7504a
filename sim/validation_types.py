"""Types of the dynamic validation: its parameters, the part and its retention, what a run
showed."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from sim.retention import Retention
from sim.tendon_drive import HandDrive, load_hand_drive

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
HAND_FRICTION = 1.0  # the hand's own coefficient: Bullet multiplies a pair's coefficients


@lru_cache(maxsize=1)
def _shipped_drive() -> HandDrive:
    return load_hand_drive()


@dataclass(frozen=True)
class ValidationConfig:
    """The validation protocol's parameters (docs/grasp_validation.md).

    - `drive`: the hand's tendon drives (assets/hand/tendon_drive.yaml); `grip` the share of the
      rated pull the drives are limited to; `verdict_grips`: weaker grips (shares of the rated
      pull) at which the grasp must extract the part too for the verdict "extracted".
    - `preload_rad`: how far past the contact posture (rad per flexion joint, up to its limit)
      the fingers are commanded: the tendon loop then pulls at its limit. `retry_preloads_rad`:
      other preloads a grasp that did not extract is tried with (none: under torque control the
      preload no longer sets the grip).
    - `friction`: the hand-part friction pair (the hand's coefficient is 1.0, the part's this,
      so Bullet's product is this); the part-housing pair is the same figure.
    - `solver_iterations`: PyBullet's solver iterations per step (the grip is a torque: the
      verdicts do not depend on it, docs/grasp_validation.md).
    - `squeeze_s`: time the fingers get to press, part in its fixture, gravity on.
    - `settle_max_translation_m`, `settle_max_rotation_rad`: a squeeze that moves the part more
      than this from the AT's pose rejects the grasp.
    - `extraction_distance_m`, `extraction_s`: the hand's travel along the extraction direction
      and its duration; `resistance_weights`: a constant extra force opposing it (in part
      weights, where the retention acts) on top of the declared retention and gravity.
    - `max_translation_m`, `max_rotation_rad`: the part held = it moved less than this relative
      to the palm; `min_extraction_travel`: share of the hand's travel the part must make.
    - `gravity_s`: each of the six gravity tests, run on the part extracted and in the hand.
    - `margin_max_weights`, `margin_bisections`: the extraction margin's search range (in part
      weights) and its bisection steps.
    - `short_squeeze_s`, `short_pull_past_clear_m`, `short_hold_s`: the margin search's and the
      perturbed runs' short extractions: a shorter squeeze (perturbed runs), a pull until the
      part is this far past its fixture, a shorter hold.
    - `robustness_runs` perturbed extractions (0: none), each with the palm moved up to
      `perturb_palm_m` / `perturb_palm_rad`, the joints up to `perturb_joint_rad`, friction and
      mass scaled by up to +-`perturb_friction` / `perturb_mass`, the grip drawn in
      `perturb_grip`; `robustness_seed` seeds them.
    """

    drive: HandDrive = field(default_factory=_shipped_drive)
    grip: float = 1.0
    verdict_grips: tuple[float, ...] = (0.5,)
    preload_rad: float = 0.25
    retry_preloads_rad: tuple[float, ...] = ()
    friction: float = 0.5
    time_step_s: float = 1.0 / 240.0
    solver_iterations: int = 300
    squeeze_s: float = 0.25
    settle_max_translation_m: float = 0.005
    settle_max_rotation_rad: float = math.radians(5.0)
    extraction_distance_m: float = 0.10
    extraction_s: float = 1.0
    resistance_weights: float = 1.0
    max_translation_m: float = 0.02
    max_rotation_rad: float = math.radians(15.0)
    min_extraction_travel: float = 0.8
    gravity_s: float = 0.5
    margin_max_weights: float = 5.0
    margin_bisections: int = 3
    robustness_runs: int = 16
    short_squeeze_s: float = 0.15
    short_pull_past_clear_m: float = 0.01
    short_hold_s: float = 0.1
    robustness_seed: int = 0
    perturb_palm_m: float = 0.003
    perturb_palm_rad: float = math.radians(3.0)
    perturb_joint_rad: float = 0.05
    perturb_friction: float = 0.3
    perturb_mass: float = 0.2
    perturb_grip: tuple[float, float] = (0.5, 1.0)
    palm_constraint_force_n: float = 2000.0


def validation_parameters(config: ValidationConfig) -> dict[str, Any]:
    """The validation's figures a set records in its `parameters` (docs/at_file_format.md)."""
    f = config.drive.flexion
    return {
        "flexion_torque_nm": config.drive.flexion_torque_nm(),
        "rated_tendon_pull_n": f.rated_tendon_pull_n,
        "tendon_moment_arm_m": f.moment_arm_m,
        "drive_reflected_inertia_kg_m2": f.reflected_inertia_kg_m2,
        "no_load_tendon_speed_m_s": f.no_load_tendon_speed_m_s,
        "grip": config.grip,
        "verdict_grips": list(config.verdict_grips),
        "friction_pair": config.friction,
        "preload_rad": config.preload_rad,
        "retry_preloads_rad": list(config.retry_preloads_rad),
        "solver_iterations": config.solver_iterations,
        "time_step_s": round(config.time_step_s, 9),
        "gravity_s": config.gravity_s,
        "extraction_distance_m": config.extraction_distance_m,
        "resistance_weights": config.resistance_weights,
        "hold_max_translation_m": config.max_translation_m,
        "hold_max_rotation_rad": round(config.max_rotation_rad, 9),
        "settle_max_translation_m": config.settle_max_translation_m,
        "settle_max_rotation_rad": round(config.settle_max_rotation_rad, 9),
        "margin_max_weights": config.margin_max_weights,
        "robustness_runs": config.robustness_runs,
        "robustness_seed": config.robustness_seed,
    }


@dataclass(frozen=True)
class GraspValidation:
    """What the simulation showed: per gravity direction (keys of GRAVITY_DIRECTIONS) whether the
    part stayed in the hand and how far it moved relative to the palm (m, rad); the extraction's
    success, the part's displacement relative to the palm and its travel along the extraction
    direction (m); how far the squeeze moved the part from the AT's pose (`settle_*`, m and rad);
    `extraction_margin_n`: the largest extra resistance (N, beyond the declared retention) it
    still extracts against (None: not searched); `robustness_pass_rate`: the share of
    `robustness_runs` perturbed extractions that succeeded (None: not run)."""

    holds: dict[str, bool]
    translation_m: dict[str, float]
    rotation_rad: dict[str, float]
    extracted: bool
    extraction_translation_m: float
    extraction_rotation_rad: float
    extraction_travel_m: float
    settle_translation_m: float = 0.0
    settle_rotation_rad: float = 0.0
    extraction_margin_n: float | None = None
    robustness_pass_rate: float | None = None
    robustness_runs: int = 0

    @property
    def directions_held(self) -> int:
        return sum(self.holds.values())

    @property
    def verdict_score(self) -> float:
        """(directions held / 6 + extracted) / 2: the figure every validated candidate has."""
        return 0.5 * self.directions_held / len(GRAVITY_DIRECTIONS) + 0.5 * float(self.extracted)

    @property
    def robustness(self) -> float:
        """In [0, 1]: the perturbed runs' pass rate where they ran (0 for a grasp that does not
        extract), else (candidates not offered, files of before them) the verdict score."""
        if self.robustness_pass_rate is not None:
            return self.robustness_pass_rate if self.extracted else 0.0
        return self.verdict_score


@dataclass(frozen=True)
class PartSpec:
    """The part: its mesh (object frame), installed pose in the world, mass (kg), COM (3,) m in
    the object frame, unit extraction direction (3,) in the world frame and its retention (None:
    a free-standing part, held by nothing but the hand)."""

    target: MeshBody
    mass: float
    com_object: NDArray[np.float64]
    extraction_direction: NDArray[np.float64]
    retention: Retention | None = None
