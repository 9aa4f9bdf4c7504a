"""The AT generation pipeline: sampling region, grasp trials in worker processes, AT selection."""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from sim.affordance_template import ATSet, GenerationStats
from sim.at_selection import are_distinct
from sim.candidate_validation import (
    characterize_offered,
    choose_candidates,
    validate_candidates,
)
from sim.errors import SimError
from sim.executors import Executor, ExecutorConfig, make_executor
from sim.generation_inputs import INPUTS_DIGEST_KEY, inputs_digest
from sim.generation_trials import build_plan, refine_near_misses, run_trials, sampling_stats
from sim.generation_workers import Outcome, neighbour_task
from sim.grasp_opposition import opposes
from sim.grasp_trial_types import REJECTION_REASONS, GraspTrialResult, TrialConfig
from sim.grip_estimate import grip_figures
from sim.hand_spec import HAND_MODEL_ID
from sim.sampling_plan import SamplingPlan
from sim.sampling_region import RegionConfig
from sim.scene_spec import (
    SceneSpec,
    appliance_scene_specs,
    default_hand_urdf,
    mesh_scene_spec,
)
from sim.set_assembly import (
    ValidatedGrasp,
    choose_templates,
    not_holding_templates,
    object_T_world,
    validation_stats,
)
from sim.validation_types import ValidationConfig, validation_parameters

logger = logging.getLogger(__name__)

ProgressCallback = Callable[[int, int, int], None]  # (trials done, trials wanted, caging so far)
# Called with the set of the grasps validated so far each time one more of them extracts the part
PartialSetCallback = Callable[[ATSet], None]


@dataclass(frozen=True)
class GenerationConfig:
    """Run parameters. `trials` = samples that pass the pre-check and are closed and evaluated;
    `keep` = most ATs in the representative set; `candidates` = diverse caging trials validated
    dynamically (the set is chosen among those that hold); `workers` None = all cores (of the
    Ray cluster with the ray executor); `executor` where the tasks run (sim/executors.py)."""

    trials: int = 1500
    keep: int = 20
    candidates: int = 48
    seed: int = 0
    workers: int | None = None
    executor: ExecutorConfig = field(default_factory=ExecutorConfig)
    chunk: int | None = None  # samples per trial task; None = the executor's samples_per_task
    max_samples_per_trial: int = 25
    trial: TrialConfig = field(default_factory=TrialConfig)
    region: RegionConfig = field(default_factory=RegionConfig)
    validation: ValidationConfig = field(default_factory=ValidationConfig)
    characterize: bool = True  # margin and perturbed runs for the offered ATs (not a preview's)


def generate(
    spec: SceneSpec,
    config: GenerationConfig = GenerationConfig(),
    progress: ProgressCallback | None = None,
    partial: PartialSetCallback | None = None,
) -> ATSet:
    """Generate the AT set of one component: sampling region, grasp trials, dynamic validation
    of `candidates` diverse caging trials, and the representative set among those that hold;
    `partial` gets the set of the candidates validated so far whenever it has grown by a grasp
    that extracts the part (the first ATs long before the whole set).

    Sample i is drawn from its own RNG stream (seed, i) and the run keeps the first `trials`
    samples (in index order) that pass the pre-check, so the set does not depend on the number of
    workers; chunks of samples run in parallel and results are merged in index order, and each
    validation is a deterministic simulation of its own.
    """
    started = time.perf_counter()
    executor = make_executor(config.executor, config.workers)
    workers = executor.workers
    try:
        plan = build_plan(spec, config, executor, workers)
        region = plan.region
        region_time = time.perf_counter() - started
        if len(region) == 0:
            raise SimError(
                f"component {spec.component}: no valid sampling region (no surface point has "
                f"{config.region.clearance * 100:.0f} cm of clearance "
                "with a collision-free palm spin)"
            )
        outcomes, first_caging = run_trials(
            spec, plan, config, executor, workers, started, progress
        )
        refined = refine_near_misses(spec, outcomes, config, executor, workers)
        sampling = sampling_stats(plan, outcomes, refined)
        validation_started = time.perf_counter()

        def assemble(validated: list[ValidatedGrasp]) -> ATSet:
            now = time.perf_counter()
            return _assemble_set(
                spec, config, plan, outcomes, validated, workers, now - started,
                region_time, first_caging, now - validation_started, sampling,
            )  # fmt: skip

        extracting_shown = 0

        def validated_so_far(validated: list[ValidatedGrasp]) -> None:
            nonlocal extracting_shown
            extracting = sum(g.validation.extracted for g in validated)
            if extracting > extracting_shown:
                extracting_shown = extracting
                assert partial is not None  # _validate gets this callback only with a partial
                partial(assemble(validated))

        validated, sampling["neighbours"] = _validate(
            spec, config, outcomes, refined, executor, workers, progress,
            validated_so_far if partial is not None else None,
        )  # fmt: skip
    finally:
        executor.shutdown(cancel_futures=True)
    return assemble(validated)


def _validate(
    spec: SceneSpec,
    config: GenerationConfig,
    outcomes: list[Outcome],
    refined: list[Outcome],
    executor: Executor,
    workers: int,
    progress: ProgressCallback | None = None,
    validated_so_far: Callable[[list[ValidatedGrasp]], None] | None = None,
) -> tuple[list[ValidatedGrasp], dict[str, int]]:
    """Validate up to `candidates` diverse opposing caging trials (the sampled ones and the
    refinements of near misses) in the workers (candidate_validation.py), then the opposing
    caging neighbours of those that held (sim/sampling_plan.py), distinct from every
    candidate. Returns the validated grasps and the neighbours' counts {"validated",
    "extracted"} (the neighbours are validated beyond the `candidates` quota)."""
    candidates = choose_candidates([*outcomes, *refined], config.candidates)
    trials = sum(not isinstance(o, str) for o in outcomes)
    caging = sum(not isinstance(o, str) and o.caging for o in outcomes)

    def chunk_done(validated: list[ValidatedGrasp]) -> None:  # lets a caller stop between chunks
        if progress is not None:
            progress(trials, config.trials, caging)
        if validated_so_far is not None:
            validated_so_far(validated)

    first = validate_candidates(spec, config.validation, candidates, executor, workers, chunk_done)
    # The neighbours of the grasps that held, distinct from every candidate validated.
    holding = [g for g in first if g.validation.extracted]
    neighbours = [
        t
        for t in neighbours_of(holding, spec, config, executor)
        if t.caging
        and opposes(t)
        and all(are_distinct(t.object_T_palm, c.object_T_palm) for c in candidates)
    ]
    more: list[ValidatedGrasp] = []
    if neighbours:

        def more_done(more_validated: list[ValidatedGrasp]) -> None:
            chunk_done([*first, *more_validated])

        more = validate_candidates(
            spec, config.validation, neighbours, executor, workers, more_done
        )
    counts = {"validated": len(more), "extracted": sum(g.validation.extracted for g in more)}
    validated = [*first, *more]
    if not config.characterize:  # a preview: the full run measures the margins
        return validated, counts
    # The grasps the set will offer get their extraction margin and perturbed runs.
    offered = characterize_offered(
        spec, config.validation, validated, config.keep, executor, workers
    )
    return offered, counts


def neighbours_of(
    holding: list[ValidatedGrasp], spec: SceneSpec, config: GenerationConfig, executor: Executor
) -> list[GraspTrialResult]:
    """The neighbour trials (sim/sampling_plan.py) of the grasps that held, closed and
    evaluated in the workers, in the holders' order."""
    parents = [g.trial for g in holding]
    futures = [
        executor.submit(neighbour_task, spec, parents[k : k + 2], config.trial)
        for k in range(0, len(parents), 2)
    ]
    return [o for f in futures for o in f.result() if not isinstance(o, str)]


def _assemble_set(
    spec: SceneSpec,
    config: GenerationConfig,
    plan: SamplingPlan,
    outcomes: list[Outcome],
    validated: list[ValidatedGrasp],
    workers: int,
    wall_time: float,
    region_time: float,
    first_caging: float | None,
    validation_time: float,
    sampling: dict[str, Any],
) -> ATSet:
    trials = [o for o in outcomes if not isinstance(o, str)]
    caging = [t for t in trials if t.caging]
    standoff = config.trial.approach.standoff_m
    templates = choose_templates(validated, config.keep, standoff, spec.component)
    stats = GenerationStats(
        samples_drawn=len(outcomes),
        rejected_precheck={r: sum(o == r for o in outcomes) for r in REJECTION_REASONS},
        trials_run=len(trials),
        caging_trials=len(caging),
        wall_time_s=wall_time,
        region_time_s=region_time,
        time_to_first_caging_s=first_caging,
        region_candidates=plan.region.candidates,
        region_entries=len(plan.region),
        max_penetration_m=max((t.max_penetration for t in trials), default=0.0),
        workers=workers,
        validation=validation_stats(
            validated,
            templates,
            spec.mass,
            validation_time,
            grip_figures(
                config.validation,
                spec.mass,
                spec.extraction_direction,
                spec.retention.force_n if spec.retention is not None else 0.0,
            ),
        ),
        sampling=sampling,
    )
    v = config.validation
    parameters = {
        "trials": config.trials,
        "keep": config.keep,
        "candidates": config.candidates,
        "contact_distance_m": config.trial.contact_distance,
        "surround_distance_m": config.trial.surround_distance,
        "max_step_travel_m": config.trial.max_step_travel,
        "penetration_tolerance_m": config.trial.penetration_tolerance,
        "approach_standoff_m": standoff,
        **validation_parameters(v),
        "mass_kg": spec.mass,
        "extraction_direction": list(spec.extraction_direction),
        "object_T_world": object_T_world(spec.target.world_T_body),
        INPUTS_DIGEST_KEY: inputs_digest(spec, config),
    }
    return ATSet(
        component=spec.component,
        appliance=spec.appliance,
        hand_model=HAND_MODEL_ID,
        com_object=np.asarray(spec.com_object, dtype=np.float64),
        mesh_sha256=spec.mesh_sha256,
        seed=config.seed,
        templates=templates,
        stats=stats,
        parameters=parameters,
        not_holding=not_holding_templates(validated, templates, standoff, spec.component),
    )


__all__ = [
    "GenerationConfig",
    "SceneSpec",
    "appliance_scene_specs",
    "default_hand_urdf",
    "generate",
    "mesh_scene_spec",
]
