"""The worker side of AT generation: per-process scene caches and the tasks (run by the
executors of sim/executors.py)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sim.grasp_trial import place_hand, run_trial
from sim.grasp_trial_types import GraspTrialResult, TrialConfig
from sim.grasp_validation import ValidationScene
from sim.physics_scene import GraspScene
from sim.sampling_plan import (
    NEIGHBOUR_SLIDES_M,
    PROBES_PER_STRATUM,
    REFINE_PER_PARENT,
    SamplingPlan,
    draw_in_stratum,
    draw_sample,
    neighbour_sample,
    probe_index,
    refine_sample,
)
from sim.sampling_region import RegionConfig, free_sectors
from sim.validation_types import GraspValidation, PartSpec, ValidationConfig
from sim.wrist import DEFAULT_WRIST

if TYPE_CHECKING:
    from sim.scene_spec import SceneSpec

Outcome = GraspTrialResult | str  # a trial result or a pre-check rejection reason
# One grasp to validate: (world_T_palm 4x4, contact posture (17,) rad, commanded posture (17,) rad)
ValidationJob = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]

_SCENES: dict[str, GraspScene] = {}
_VALIDATION_SCENES: dict[tuple[str, ValidationConfig], ValidationScene] = {}


def scene_for(spec: SceneSpec) -> GraspScene:
    """This process's trial scene of `spec` (built once per process)."""
    key = spec.key
    if key not in _SCENES:
        _SCENES[key] = GraspScene(
            spec.hand_urdf, spec.target, spec.boxes, spec.obstacles, spec.wrist or DEFAULT_WRIST
        )
    return _SCENES[key]


def validation_scene_for(spec: SceneSpec, config: ValidationConfig) -> ValidationScene:
    """This process's validation scene of `spec` under `config` (built once per process)."""
    key = (spec.key, config)
    if key not in _VALIDATION_SCENES:
        part = PartSpec(
            spec.target,
            spec.mass,
            spec.com_object,
            np.asarray(spec.extraction_direction),
            spec.retention,
        )
        _VALIDATION_SCENES[key] = ValidationScene(
            spec.hand_urdf, part, spec.boxes, spec.obstacles, config
        )
    return _VALIDATION_SCENES[key]


def sectors_task(
    spec: SceneSpec,
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    offset: int,
    config: RegionConfig,
) -> list[tuple[int, float]]:
    scene = scene_for(spec)
    return [
        (k + offset, s)
        for k, s in free_sectors(scene, spec.target.world_T_body, points, normals, config)
    ]


def trials_task(
    spec: SceneSpec, plan: SamplingPlan, seed: int, start: int, stop: int, config: TrialConfig
) -> list[Outcome]:
    """Samples start..stop-1 of the run (sim/sampling_plan.py), each closed and evaluated."""
    scene = scene_for(spec)
    return [
        run_trial(
            scene,
            spec.target.world_T_body,
            spec.com_object,
            draw_sample(plan, spec.com_object, seed, index, config.palm_gap),
            config,
        )
        for index in range(start, stop)
    ]


def characterization_task(
    spec: SceneSpec,
    config: ValidationConfig,
    jobs: Sequence[tuple[ValidationJob, GraspValidation]],
) -> list[GraspValidation]:
    """Each validation of `jobs` with its extraction margin and perturbed runs (an offered AT's)."""
    scene = validation_scene_for(spec, config)
    return [scene.characterize(pose, contact, target, v) for (pose, contact, target), v in jobs]


def probe_task(
    spec: SceneSpec, plan: SamplingPlan, seed: int, strata: Sequence[int], config: TrialConfig
) -> list[int]:
    """For each of `strata`, how many of its PROBES_PER_STRATUM probe samples place the open
    hand on the part clear of the housing (the pre-check and the approach, no closing)."""
    scene = scene_for(spec)
    counts = []
    for stratum in strata:
        passed = 0
        for k in range(PROBES_PER_STRATUM):
            sample = draw_in_stratum(
                plan, stratum, spec.com_object, seed, probe_index(stratum, k), config.palm_gap
            )
            passed += not isinstance(
                place_hand(scene, spec.target.world_T_body, sample, config), str
            )
        counts.append(passed)
    return counts


def refine_task(
    spec: SceneSpec, parents: Sequence[GraspTrialResult], seed: int, config: TrialConfig
) -> list[Outcome]:
    """The REFINE_PER_PARENT local refinements of each near miss in `parents`, in order."""
    scene = scene_for(spec)
    return [
        run_trial(
            scene,
            spec.target.world_T_body,
            spec.com_object,
            refine_sample(parent, seed, k),
            config,
        )
        for parent in parents
        for k in range(REFINE_PER_PARENT)
    ]


def validation_task(
    spec: SceneSpec,
    config: ValidationConfig,
    jobs: Sequence[ValidationJob],
    only_if_extracted: bool = False,
) -> list[GraspValidation | None]:
    """Validate `jobs`; with `only_if_extracted` a grasp that does not extract gives None."""
    scene = validation_scene_for(spec, config)
    run = scene.validate_if_extracted if only_if_extracted else scene.validate
    return [run(pose, contact, target) for pose, contact, target in jobs]


def neighbour_task(
    spec: SceneSpec, parents: Sequence[GraspTrialResult], config: TrialConfig
) -> list[Outcome]:
    """The neighbours (NEIGHBOUR_SLIDES_M) of each grasp that held in `parents`, in order."""
    scene = scene_for(spec)
    return [
        run_trial(
            scene,
            spec.target.world_T_body,
            spec.com_object,
            neighbour_sample(parent, k),
            config,
        )
        for parent in parents
        for k in range(len(NEIGHBOUR_SLIDES_M))
    ]
