"""Affordance Templates and AT sets as typed values (their JSON format: sim/at_file.py)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sim.validation_types import GraspValidation

QUALITY_LEVELS = ("High", "Medium", "Low")


@dataclass(frozen=True)
class Approach:
    """How the hand comes to the grasp: the pre-grasp palm pose `object_T_pregrasp` (4x4, object
    frame, `standoff_m` m back along the palm normal) and the pre-shape pulses (7, eq. 3 order)
    it approaches in; the straight path from there to the grasp pose was swept collision-free."""

    object_T_pregrasp: NDArray[np.float64]
    preshape_actuation: tuple[int, ...]
    standoff_m: float


@dataclass(frozen=True)
class AffordanceTemplate:
    """One representative enveloping grasp.

    `object_T_palm` 4x4 (object frame, m); `joint_positions` rad by joint name: the contact
    posture (drawn as the ghost); `target_joint_positions` the commanded posture (contact plus
    preload) and `actuation` its 7 integer pulses of eq. (3), what the hand is sent;
    `contact_actuation` the pulses of the contact posture; `points` (N, 3) m, object frame, the
    representative points P; `d_h` m (eq. 2); `d_h_normalized` in [0, 1] over its set; `color`
    RGB in [0, 1]; `validation` what the dynamic simulation showed, `robustness` in [0, 1].
    """

    id: str
    trial_index: int
    object_T_palm: NDArray[np.float64]
    actuation: tuple[int, ...]
    joint_positions: dict[str, float]
    points: NDArray[np.float64]
    contact_links: tuple[str, ...]
    surrounding_links: tuple[str, ...]
    caging: bool
    d_h: float
    d_h_normalized: float
    color: tuple[float, float, float]
    quality: str
    target_joint_positions: dict[str, float]
    contact_actuation: tuple[int, ...]
    fingers_without_contact: tuple[str, ...]
    approach: Approach
    validation: GraspValidation

    @property
    def robustness(self) -> float:
        return self.validation.robustness


@dataclass(frozen=True)
class GenerationStats:
    """How a set was generated. Times in s, penetration in m."""

    samples_drawn: int
    rejected_precheck: dict[str, int]
    trials_run: int
    caging_trials: int
    wall_time_s: float
    region_time_s: float
    time_to_first_caging_s: float | None
    region_candidates: int
    region_entries: int
    max_penetration_m: float
    workers: int
    validation: ValidationStats
    # Per sampling stratum (face or hook) and for the refinements of near misses, the counts of
    # samples, trials, caging and opposing trials (sim/generation_trials.sampling_stats); and
    # "neighbours": the neighbours of holding grasps validated beyond the candidate quota
    # {"validated", "extracted"} (sim/generation.py).
    sampling: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ValidationStats:
    """The dynamic validation of a run. `candidates`: diverse caging trials validated;
    `extracted`: how many of them extracted the part; `time_s`; `spearman_d_h_robustness`
    over the candidates (None without spread); `table_i`: per quality level (normalised d_h over
    the candidates) {"attempts", "extracted"}, the simulated Table I; `verdict`: one sentence
    saying whether the set meets its target and why not; `grip_needed_n`: the squeeze (N) two
    opposing sides must press with for friction to carry the part's weight and its declared
    resistance, `grip_available_n`: the most this hand presses with (sim/grip_estimate.py;
    None in files written before they were recorded)."""

    candidates: int
    extracted: int
    time_s: float
    spearman_d_h_robustness: float | None
    table_i: dict[str, dict[str, int]]
    verdict: str
    grip_needed_n: float | None = None
    grip_available_n: float | None = None


@dataclass(frozen=True)
class ATSet:
    """The ATs of one component, with the data needed to place and judge them."""

    component: str
    appliance: str | None
    hand_model: str
    com_object: NDArray[np.float64]
    mesh_sha256: str
    seed: int
    templates: tuple[AffordanceTemplate, ...]
    stats: GenerationStats
    parameters: dict[str, Any] = field(default_factory=dict)
    # A set without ATs keeps its best caging grasps that did not hold in simulation, to be
    # shown on request (grey, "does not hold in simulation"); never offered as targets.
    not_holding: tuple[AffordanceTemplate, ...] = ()
