"""From validated grasp trials to the AT set: selection of the grasps that hold, ranking,
normalisation, colours, and the validation statistics (Spearman, simulated Table I)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.stats import spearmanr

from sim.affordance_template import (
    QUALITY_LEVELS,
    AffordanceTemplate,
    Approach,
    ValidationStats,
)
from sim.approach import pregrasp_pose
from sim.at_selection import d_h_color, normalize_d_h, quality_level, select_diverse
from sim.grasp_opposition import APPROACH_SEPARATION_RAD
from sim.grasp_trial_types import GraspTrialResult
from sim.hand_spec import ALL_JOINT_NAMES
from sim.transforms import invert
from sim.validation_types import GraspValidation

# Targets of a set (issue "Grasps that hold"): the share of its ATs that extract the part.
EXTRACTION_TARGET = 0.8
HEAVY_PART_KG = 2.0
HEAVY_EXTRACTION_TARGET = 0.4


@dataclass(frozen=True)
class ValidatedGrasp:
    """A caging trial with its commanded posture (17 joints rad by name, and its 7 pulses) and
    what the dynamic validation of it showed."""

    trial: GraspTrialResult
    target_joints: dict[str, float]
    actuation: tuple[int, ...]
    validation: GraspValidation


def rank_key(grasp: ValidatedGrasp) -> tuple[float, ...]:
    """The default order: grasps that extract first, then by the share of perturbed runs that
    extract, then by extraction margin (N), directions held, and d_h."""
    v = grasp.validation
    return (
        -float(v.extracted),
        -(v.robustness_pass_rate or 0.0),
        -(v.extraction_margin_n or 0.0),
        -v.directions_held,
        grasp.trial.d_h,
        grasp.trial.index,
    )


def choose_templates(
    validated: Sequence[ValidatedGrasp],
    keep: int,
    standoff_m: float,
    component: str,
) -> tuple[AffordanceTemplate, ...]:
    """The representative set: a diverse choice (farthest-point) of up to `keep` among the
    grasps that extracted the part in simulation, starting from the best by `rank_key` and, if
    any holds from an approach 30 degrees or more from the best's, that approach's best next
    (the set spans two approaches). A grasp that failed validation is never offered: a part no
    grasp holds gets an empty set, and its verdict says so. Ranked by `rank_key`, d_h
    normalised over the set."""
    holding = [g for g in validated if g.validation.extracted]
    by_index = {g.trial.index: g for g in holding}
    picked = select_diverse(
        [g.trial for g in holding],
        keep,
        key=lambda t: rank_key(by_index[t.index]),
        second_approach_rad=APPROACH_SEPARATION_RAD,
    )
    chosen = sorted((by_index[t.index] for t in picked), key=rank_key)
    normalized = normalize_d_h([g.trial.d_h for g in chosen])
    return tuple(
        _template(g, float(n), standoff_m, component)
        for g, n in zip(chosen, normalized, strict=True)
    )


NOT_HOLDING_SHOWN = 5  # caging grasps that did not hold, kept with a set that has no AT


def not_holding_templates(
    validated: Sequence[ValidatedGrasp],
    templates: Sequence[AffordanceTemplate],
    standoff_m: float,
    component: str,
) -> tuple[AffordanceTemplate, ...]:
    """For a set without ATs, its best NOT_HOLDING_SHOWN validated caging grasps (by
    `rank_key`: most directions held, then d_h), none of which extracted the part: shown on
    request, never offered."""
    if templates:
        return ()
    best = sorted(validated, key=rank_key)[:NOT_HOLDING_SHOWN]
    normalized = normalize_d_h([g.trial.d_h for g in best])
    return tuple(
        _template(g, float(n), standoff_m, component)
        for g, n in zip(best, normalized, strict=True)
        if not g.validation.extracted
    )


def _template(
    grasp: ValidatedGrasp, normalized: float, standoff_m: float, component: str
) -> AffordanceTemplate:
    t = grasp.trial
    return AffordanceTemplate(
        id=f"{component}-{t.index:06d}",
        trial_index=t.index,
        object_T_palm=t.object_T_palm,
        actuation=grasp.actuation,
        joint_positions=dict(
            zip(ALL_JOINT_NAMES, (float(v) for v in t.joint_positions), strict=True)
        ),
        points=t.points,
        contact_links=t.contact_links,
        surrounding_links=t.surrounding_links,
        caging=t.caging,
        d_h=t.d_h,
        d_h_normalized=normalized,
        color=d_h_color(normalized),
        quality=quality_level(normalized),
        target_joint_positions=dict(grasp.target_joints),
        contact_actuation=t.actuation,
        fingers_without_contact=t.fingers_without_contact,
        approach=Approach(
            object_T_pregrasp=pregrasp_pose(t.object_T_palm, standoff_m),
            preshape_actuation=t.preshape_actuation,
            standoff_m=standoff_m,
        ),
        validation=grasp.validation,
    )


def _spearman(x: NDArray[np.float64], y: NDArray[np.float64]) -> float | None:
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return None
    value = float(spearmanr(x, y).statistic)
    return value if math.isfinite(value) else None


def validation_stats(
    validated: Sequence[ValidatedGrasp],
    templates: Sequence[AffordanceTemplate],
    mass: float,
    time_s: float,
    grip: tuple[float, float] | None = None,
) -> ValidationStats:
    """Statistics over the validated candidates, and the set's verdict against its target;
    `grip` (needed N, available N, sim/grip_estimate.py) is recorded and, for a set without
    ATs, said in its verdict."""
    d_h = np.array([g.trial.d_h for g in validated], dtype=np.float64)
    # Over all candidates: the score each of them has (the perturbed runs are the offered ATs').
    robustness = np.array([g.validation.verdict_score for g in validated], dtype=np.float64)
    levels = [quality_level(float(n)) for n in normalize_d_h(d_h)]
    table = {
        level: {
            "attempts": sum(lv == level for lv in levels),
            "extracted": sum(
                lv == level and g.validation.extracted
                for lv, g in zip(levels, validated, strict=True)
            ),
        }
        for level in QUALITY_LEVELS
    }
    extracted = sum(g.validation.extracted for g in validated)
    return ValidationStats(
        candidates=len(validated),
        extracted=extracted,
        time_s=time_s,
        spearman_d_h_robustness=_spearman(d_h, robustness),
        table_i=table,
        verdict=_verdict(validated, templates, mass) + _grip_clause(templates, grip),
        grip_needed_n=None if grip is None else grip[0],
        grip_available_n=None if grip is None else grip[1],
    )


def _grip_clause(templates: Sequence[AffordanceTemplate], grip: tuple[float, float] | None) -> str:
    """For a set without ATs: the grip the part needs and what the hand has, in words."""
    if templates or grip is None:
        return ""
    needed, available = grip
    comparison = (
        "more than the hand has"
        if needed > available
        else "within what the hand has, yet no grasp found held it"
    )
    return (
        f"; held by friction between two opposing sides against its weight, the pull and its "
        f"fixture's retention it needs a squeeze of about "
        f"{needed:.0f} N, {comparison}: at most {available:.0f} N from its four fingertips"
    )


def _verdict(
    validated: Sequence[ValidatedGrasp], templates: Sequence[AffordanceTemplate], mass: float
) -> str:
    """One sentence: the set against its target (its ATs extract the part: 80 %, 40 % for a part
    of 2 kg or more; three ATs, the first three holding in 4 or more directions), and the share of
    the validated candidates that extracted it."""
    target = HEAVY_EXTRACTION_TARGET if mass >= HEAVY_PART_KG else EXTRACTION_TARGET
    if not validated:
        return "no caging grasp to validate: no AT"
    extracting = sum(g.validation.extracted for g in validated)
    yield_note = (
        f"{extracting} of {len(validated)} validated candidates extract it "
        f"({extracting / len(validated):.0%})"
    )
    if not templates:
        return (
            f"BELOW target: none of {len(validated)} validated candidates extracts the "
            f"{mass:g} kg part against its weight with this hand: no AT is offered"
        )
    share = sum(t.validation.extracted for t in templates) / len(templates)
    top = templates[:3]
    held = [t.validation.directions_held for t in top]
    met = share >= target and len(top) == 3 and min(held) >= 4
    return (
        f"{'meets' if met else 'BELOW'} target: {share:.0%} of the {len(templates)} ATs "
        f"offered extract the {mass:g} kg part in simulation (target {target:.0%}), the first "
        f"{len(top)} hold in {', '.join(map(str, held))} of 6 directions (target: three ATs, 4 "
        f"or more); {yield_note}"
    )


def object_T_world(world_T_object: NDArray[np.float64]) -> list[list[float]]:
    return cast(list[list[float]], np.round(invert(world_T_object), 9).tolist())
