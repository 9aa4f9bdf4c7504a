"""The sampling stages of AT generation: the sampling plan (region, faces, hooks), the grasp
trials in the workers, and the local refinement of near misses."""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Sequence
from concurrent.futures import Future
from typing import TYPE_CHECKING, Any

import numpy as np
import trimesh

from sim.at_selection import select_diverse
from sim.component_mesh import outward_face_normals
from sim.executors import Executor
from sim.generation_workers import (
    Outcome,
    probe_task,
    refine_task,
    scene_for,
    sectors_task,
    trials_task,
)
from sim.grasp_opposition import opposes
from sim.grasp_trial_types import GraspTrialResult
from sim.sampling_plan import REFINE_PER_PARENT, SamplingPlan, supported_hook
from sim.sampling_region import assemble_region, candidate_points

if TYPE_CHECKING:
    from sim.generation import GenerationConfig
    from sim.scene_spec import SceneSpec

logger = logging.getLogger(__name__)

ProgressCallback = Callable[[int, int, int], None]  # (trials done, trials wanted, caging so far)
# Near misses refined per run: a diverse choice of at most this many, and no more than makes
# the refinements REFINE_SHARE of the run's trials (a quick preview refines a few).
REFINE_PARENTS = 24
REFINE_SHARE = 0.1
_SUPPORT_PROBES = 512


def part_axes(mesh: trimesh.Trimesh) -> np.ndarray:
    """The part's box axes (3, 3), columns, object frame: those of its oriented bounding box."""
    try:
        axes = np.asarray(mesh.bounding_box_oriented.primitive.transform, dtype=np.float64)[:3, :3]
    except Exception:  # a degenerate hull: fall back to the object frame's axes
        return np.eye(3)
    return axes if np.all(np.isfinite(axes)) else np.eye(3)


def build_plan(
    spec: SceneSpec, config: GenerationConfig, executor: Executor, workers: int
) -> SamplingPlan:
    """The sampling region (its spins tested in the workers), grouped by face along the part's
    box axes, and the hooks if the part rests on something."""
    mesh = trimesh.Trimesh(spec.target.vertices, spec.target.faces, process=False)
    probe = scene_for(spec)
    world_T_object = spec.target.world_T_body
    points, normals = candidate_points(
        mesh, spec.com_object, world_T_object, probe, config.seed, config.region
    )
    bounds = np.linspace(0, len(points), workers * 2 + 1).astype(int)
    futures = [
        executor.submit(sectors_task, spec, points[a:b], normals[a:b], int(a), config.region)
        for a, b in zip(bounds[:-1], bounds[1:], strict=False)
        if b > a
    ]
    sectors = [pair for f in futures for pair in f.result()]
    axes = part_axes(mesh)
    region = assemble_region(points, normals, sectors, config.region, axes)
    rng = np.random.default_rng(np.random.SeedSequence([config.seed, 0x5B]))
    probes, faces = trimesh.sample.sample_surface(mesh, _SUPPORT_PROBES, seed=rng)
    hook = supported_hook(
        np.asarray(mesh.convex_hull.vertices),
        probes,
        outward_face_normals(mesh, spec.com_object)[faces],
        world_T_object,
        probe,
    )
    plan = SamplingPlan(region, hook, axes)
    if not len(region):
        return plan
    strata = list(range(plan.strata))
    bounds = np.linspace(0, len(strata), min(len(strata), 2 * workers) + 1).astype(int)
    futures = [
        executor.submit(probe_task, spec, plan, config.seed, strata[a:b], config.trial)
        for a, b in zip(bounds[:-1], bounds[1:], strict=False)
        if b > a
    ]
    passed = [count for f in futures for count in f.result()]
    open_strata = tuple(s for s, count in zip(strata, passed, strict=True) if count > 0)
    return dataclasses.replace(plan, open_strata=open_strata or None)


def run_trials(
    spec: SceneSpec,
    plan: SamplingPlan,
    config: GenerationConfig,
    executor: Executor,
    workers: int,
    started: float,
    progress: ProgressCallback | None,
) -> tuple[list[Outcome], float | None]:
    """The first `config.trials` samples (in index order) that pass the pre-check, with the
    rejections among them; and the time (s since `started`) the first caging trial came."""
    max_samples = config.trials * config.max_samples_per_trial
    pending: dict[int, Future[list[Outcome]]] = {}
    done: dict[int, list[Outcome]] = {}
    next_start, prefix_end, trials_in_prefix, caging_seen = 0, 0, 0, 0
    first_caging: float | None = None
    while trials_in_prefix < config.trials and prefix_end < max_samples:
        while len(pending) < 2 * workers and next_start < max_samples:
            stop = min(next_start + (config.chunk or executor.samples_per_task), max_samples)
            pending[next_start] = executor.submit(
                trials_task, spec, plan, config.seed, next_start, stop, config.trial
            )
            next_start = stop
        start = min(pending)  # the chunk that extends the contiguous prefix
        done[start] = pending.pop(start).result()
        while prefix_end in done:
            chunk = done[prefix_end]
            passed = [o for o in chunk if not isinstance(o, str)]
            trials_in_prefix += len(passed)
            caging_now = sum(o.caging for o in passed)
            if caging_now and first_caging is None:
                first_caging = time.perf_counter() - started
            caging_seen += caging_now
            prefix_end += len(chunk)
            if progress is not None:
                progress(min(trials_in_prefix, config.trials), config.trials, caging_seen)
    for future in pending.values():
        future.cancel()
    ordered = [o for s in sorted(done) if s < prefix_end for o in done[s]]
    kept: list[Outcome] = []
    count = 0
    for outcome in ordered:
        if count >= config.trials:
            break
        kept.append(outcome)
        count += not isinstance(outcome, str)
    if count < config.trials:
        logger.warning(
            "%s: only %d of %d trials passed the pre-check in %d samples",
            spec.component,
            count,
            config.trials,
            len(kept),
        )
    return kept, first_caging


def is_near_miss(trial: GraspTrialResult) -> bool:
    """A trial worth refining: it cages without opposing, or opposes without caging."""
    return trial.caging != opposes(trial)


def refine_near_misses(
    spec: SceneSpec,
    outcomes: Sequence[Outcome],
    config: GenerationConfig,
    executor: Executor,
    workers: int,
) -> list[Outcome]:
    """Refinements (sim/sampling_plan.py) of a diverse choice of near misses (up to
    REFINE_PARENTS, and REFINE_SHARE of the trials), in the parents' order (so the result does
    not depend on the worker count)."""
    near = [o for o in outcomes if not isinstance(o, str) and is_near_miss(o)]
    budget = min(REFINE_PARENTS, max(1, round(REFINE_SHARE * config.trials / REFINE_PER_PARENT)))
    parents = sorted(select_diverse(near, budget), key=lambda t: t.index)
    if not parents:
        return []
    chunk = max(1, -(-len(parents) // (2 * workers)))
    futures = [
        executor.submit(refine_task, spec, parents[k : k + chunk], config.seed, config.trial)
        for k in range(0, len(parents), chunk)
    ]
    return [o for f in futures for o in f.result()]


def sampling_stats(
    plan: SamplingPlan, outcomes: Sequence[Outcome], refined: Sequence[Outcome]
) -> dict[str, Any]:
    """Per stratum (face or hook): samples drawn, trials closed, caging, opposing, opposing and
    caging; and the refinements: near misses refined, trials, opposing caging ones found."""
    names = plan.stratum_names()
    rows = {
        names[s]: {"samples": 0, "trials": 0, "caging": 0, "opposing": 0, "both": 0}
        for s in plan.cycle
    }
    for index, outcome in enumerate(outcomes):  # outcome k is sample k
        stratum = plan.stratum_of(index)
        assert stratum is not None  # outcomes are samples, whose indices are below REFINE_OFFSET
        row = rows[names[stratum]]
        row["samples"] += 1
        if isinstance(outcome, str):
            continue
        row["trials"] += 1
        row["caging"] += int(outcome.caging)
        row["opposing"] += int(opposes(outcome))
        row["both"] += int(outcome.caging and opposes(outcome))
    trials = [o for o in refined if not isinstance(o, str)]
    return {
        "strata": rows,
        "closed_strata": [names[s] for s in range(plan.strata) if s not in plan.cycle],
        "refinement": {
            "near_misses": len(refined) // REFINE_PER_PARENT,
            "samples": len(refined),
            "trials": len(trials),
            "opposing_caging": sum(t.caging and opposes(t) for t in trials),
        },
    }
