"""Dynamic validation of the caging trials chosen as candidates, in the generation's workers."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from sim.at_selection import select_diverse
from sim.executors import Executor
from sim.generation_workers import (
    Outcome,
    ValidationJob,
    characterization_task,
    validation_task,
)
from sim.grasp_command import commanded_joints, joint_vector, pulses_for
from sim.grasp_opposition import approach_clusters, envelopment, opposes
from sim.grasp_trial_types import GraspTrialResult
from sim.hand_spec import ALL_JOINT_NAMES
from sim.scene_spec import SceneSpec
from sim.set_assembly import ValidatedGrasp
from sim.validation_types import GraspValidation, ValidationConfig

# Called after each chunk of validations with the candidates validated so far (in the
# candidates' order; a result that did not extract may still be replaced by a retry); lets a
# caller report progress, show the grasps that hold so far, or stop.
ChunkDone = Callable[[list[ValidatedGrasp]], None]
# A commanded posture (17 joints, rad by name) and its validation (None: a retry that did not
# extract the part)
Commanded = tuple[dict[str, float], GraspValidation | None]
ChunkValidated = Callable[[Sequence[int], Sequence[Commanded]], None]


def choose_candidates(outcomes: Sequence[Outcome], count: int) -> list[GraspTrialResult]:
    """Up to `count` opposing caging trials to validate: a trial that does not oppose
    (sim/grasp_opposition.py) pushes the part away when it squeezes and is never validated,
    even when too few others are left to fill the quota.

    The opposing caging trials are clustered by approach direction (palm normals 30 degrees
    apart); the quota goes round the clusters (largest first) one candidate at a time, so every
    approach that found grasps is validated; within a cluster the choice is farthest-point
    diverse, starting from the most enveloping trial (palm and proximal phalanges in contact:
    a fingertip grasp is ejected by equal tendon torques), then the smallest d_h."""
    caging = [o for o in outcomes if not isinstance(o, str) and o.caging and opposes(o)]
    caging.sort(key=_preference)
    labels = approach_clusters([t.object_T_palm for t in caging])
    clusters = [[t for t, k in zip(caging, labels, strict=True) if k == c] for c in set(labels)]
    clusters.sort(key=lambda members: (-len(members), _preference(members[0])))
    shares = [0] * len(clusters)
    left = count
    while left > 0 and any(s < len(c) for s, c in zip(shares, clusters, strict=True)):
        for i, members in enumerate(clusters):
            if left > 0 and shares[i] < len(members):
                shares[i] += 1
                left -= 1
    chosen = [
        t
        for members, share in zip(clusters, shares, strict=True)
        for t in select_diverse(members, share, key=_preference)
    ]
    return sorted(chosen, key=_preference)


def _preference(trial: GraspTrialResult) -> tuple[float, float, int]:
    return (-envelopment(trial), trial.d_h, trial.index)


def validate_candidates(
    spec: SceneSpec,
    config: ValidationConfig,
    candidates: Sequence[GraspTrialResult],
    executor: Executor,
    workers: int,
    chunk_done: ChunkDone | None = None,
) -> list[ValidatedGrasp]:
    """Validate every candidate commanded with `config.preload_rad`; a candidate that does not
    extract the part is tried again with each of `config.retry_preloads_rad` in turn (a lighter
    squeeze pushes an unbalanced grasp less far out of place), and that commanded posture
    replaces the first only if it extracts the part. A retry runs its extraction first and the
    gravity tests only after it succeeded, so a retry that fails costs no gravity tests.
    Results in the candidates' order; each validation is a deterministic simulation of its own,
    so the outcome does not depend on the number of workers."""
    results: list[tuple[dict[str, float], GraspValidation] | None] = [None] * len(candidates)

    def chunk_validated(indices: Sequence[int], outcomes: Sequence[Commanded]) -> None:
        for i, (target, validation) in zip(indices, outcomes, strict=True):
            if validation is not None:  # None: a retry that did not extract
                results[i] = (target, validation)
        if chunk_done is not None:
            chunk_done(_validated(candidates, results))

    everyone = list(range(len(candidates)))
    _validation_round(
        spec, config, candidates, everyone, config.preload_rad, executor, workers,
        chunk_validated, False,
    )  # fmt: skip
    for preload in config.retry_preloads_rad:
        retry = [i for i, result in enumerate(results) if result and not result[1].extracted]
        if not retry:
            break
        _validation_round(
            spec, config, candidates, retry, preload, executor, workers, chunk_validated, True
        )
    assert all(r is not None for r in results)  # the full protocol always gives a result
    return _validated(candidates, results)


def _validated(
    candidates: Sequence[GraspTrialResult],
    results: Sequence[tuple[dict[str, float], GraspValidation] | None],
) -> list[ValidatedGrasp]:
    """The candidates with a validation so far, in their order."""
    validated = []
    for trial, result in zip(candidates, results, strict=True):
        if result is not None:
            target, validation = result
            validated.append(ValidatedGrasp(trial, target, pulses_for(target), validation))
    return validated


def _validation_round(
    spec: SceneSpec,
    config: ValidationConfig,
    candidates: Sequence[GraspTrialResult],
    indices: Sequence[int],
    preload: float,
    executor: Executor,
    workers: int,
    chunk_validated: ChunkValidated,
    only_if_extracted: bool,
) -> None:
    """Validate the candidates at `indices` commanded with `preload` in the workers and hand
    each chunk's (indices, [(commanded posture, validation)]) to `chunk_validated` as it is
    done, in submission order; with `only_if_extracted` a candidate that does not extract the
    part gives None."""
    targets: list[dict[str, float]] = []
    jobs: list[ValidationJob] = []
    for i in indices:
        trial = candidates[i]
        contact = dict(zip(ALL_JOINT_NAMES, (float(v) for v in trial.joint_positions), strict=True))
        target = commanded_joints(contact, preload)
        targets.append(target)
        jobs.append(
            (
                spec.target.world_T_body @ trial.object_T_palm,
                joint_vector(contact),
                joint_vector(target),
            )
        )
    # Small chunks: a grasp that holds costs several times one that drops the part, and
    # large chunks would leave a worker idle while another finishes a costly one.
    chunk = max(1, -(-len(jobs) // (6 * workers)))
    starts = range(0, len(jobs), chunk)
    futures = [
        executor.submit(validation_task, spec, config, jobs[k : k + chunk], only_if_extracted)
        for k in starts
    ]
    for k, future in zip(starts, futures, strict=True):
        validations = future.result()
        chunk_validated(
            indices[k : k + chunk], list(zip(targets[k : k + chunk], validations, strict=True))
        )


def characterize_offered(
    spec: SceneSpec,
    config: ValidationConfig,
    validated: Sequence[ValidatedGrasp],
    keep: int,
    executor: Executor,
    workers: int,
) -> list[ValidatedGrasp]:
    """`validated` with the extraction margin and the perturbed runs' pass rate added to the
    grasps the set will offer (set_assembly.choose_templates' diverse choice of `keep` among
    those that extract; the others are left as they are): some twenty short extractions each,
    spent on the ATs shown only. Same result for any number of workers."""
    holding = [g.trial for g in validated if g.validation.extracted]
    offered = {t.index for t in select_diverse(holding, keep)}
    picked = [k for k, g in enumerate(validated) if g.trial.index in offered]
    jobs = []
    for k in picked:
        g = validated[k]
        contact = dict(
            zip(ALL_JOINT_NAMES, (float(v) for v in g.trial.joint_positions), strict=True)
        )
        pose = spec.target.world_T_body @ g.trial.object_T_palm
        jobs.append(((pose, joint_vector(contact), joint_vector(g.target_joints)), g.validation))
    result = list(validated)
    if not jobs:
        return result
    chunk = max(1, -(-len(jobs) // (2 * workers)))
    starts = range(0, len(jobs), chunk)
    futures = [
        executor.submit(characterization_task, spec, config, jobs[s : s + chunk]) for s in starts
    ]
    for s, future in zip(starts, futures, strict=True):
        for k, validation in zip(picked[s : s + chunk], future.result(), strict=True):
            g = result[k]
            result[k] = ValidatedGrasp(g.trial, g.target_joints, g.actuation, validation)
    return result
