"""Dynamic validation of the caging trials chosen as candidates, in the generation's workers."""

from __future__ import annotations

from collections.abc import Callable, Sequence

from sim.at_selection import select_diverse
from sim.executors import Executor
from sim.generation_workers import Outcome, ValidationJob, validation_task
from sim.grasp_command import commanded_joints, joint_vector, pulses_for
from sim.grasp_trial import GraspTrialResult
from sim.grasp_validation import GraspValidation, ValidationConfig
from sim.hand_spec import ALL_JOINT_NAMES
from sim.scene_spec import SceneSpec
from sim.set_assembly import ValidatedGrasp

ChunkDone = Callable[[], None]  # called after each chunk of validations (lets a caller stop)


def opposes(trial: GraspTrialResult) -> bool:
    """The thumb and at least two of the four fingers touch the part."""
    loose = set(trial.fingers_without_contact)
    return "thumb" not in loose and len(loose) <= 2


def choose_candidates(outcomes: Sequence[Outcome], count: int) -> list[GraspTrialResult]:
    """A diverse choice (farthest-point, best d_h first) of `count` caging trials, those whose
    thumb opposes at least two touching fingers first: a hand that touches the part from one
    side only pushes it away when it squeezes."""
    caging = [o for o in outcomes if not isinstance(o, str) and o.caging]
    candidates = select_diverse([t for t in caging if opposes(t)], count)
    return candidates + select_diverse(
        [t for t in caging if not opposes(t)], count - len(candidates)
    )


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
    first = _validation_round(
        spec, config, candidates, config.preload_rad, executor, workers, chunk_done, False
    )
    results: list[tuple[dict[str, float], GraspValidation]] = []
    for target, validation in first:
        assert validation is not None  # the full protocol always gives a result
        results.append((target, validation))
    for preload in config.retry_preloads_rad:
        retry = [i for i, (_, validation) in enumerate(results) if not validation.extracted]
        if not retry:
            break
        again = _validation_round(
            spec, config, [candidates[i] for i in retry], preload, executor, workers,
            chunk_done, True,
        )  # fmt: skip
        for i, (target, validation) in zip(retry, again, strict=True):
            if validation is not None:
                results[i] = (target, validation)
    return [
        ValidatedGrasp(trial, target, pulses_for(target), validation)
        for trial, (target, validation) in zip(candidates, results, strict=True)
    ]


def _validation_round(
    spec: SceneSpec,
    config: ValidationConfig,
    candidates: Sequence[GraspTrialResult],
    preload: float,
    executor: Executor,
    workers: int,
    chunk_done: ChunkDone | None,
    only_if_extracted: bool,
) -> list[tuple[dict[str, float], GraspValidation | None]]:
    """Validate `candidates` commanded with `preload` in the workers; with `only_if_extracted`
    a candidate that does not extract the part gives None."""
    targets: list[dict[str, float]] = []
    jobs: list[ValidationJob] = []
    for trial in candidates:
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
    futures = [
        executor.submit(validation_task, spec, config, jobs[i : i + chunk], only_if_extracted)
        for i in range(0, len(jobs), chunk)
    ]
    validations: list[GraspValidation | None] = []
    for future in futures:
        validations += future.result()
        if chunk_done is not None:
            chunk_done()
    return list(zip(targets, validations, strict=True))
