"""The representative set offers only grasps that extracted their part; its verdict."""

from __future__ import annotations

import numpy as np

from sim.grasp_trial_types import GraspTrialResult
from sim.hand_spec import ALL_JOINT_NAMES
from sim.set_assembly import ValidatedGrasp, choose_templates, validation_stats
from sim.transforms import se3
from sim.validation_types import GRAVITY_DIRECTIONS, GraspValidation


def _grasp(index: int, extracted: bool, held: int) -> ValidatedGrasp:
    """A validated grasp whose palm sits 10 cm from the others' (so all are distinct)."""
    trial = GraspTrialResult(
        index=index,
        object_T_palm=se3(np.eye(3), np.array([0.1 * index, 0.0, 0.0])),
        actuation=(0,) * 7,
        joint_positions=np.zeros(len(ALL_JOINT_NAMES)),
        contact_links=("palm",),
        surrounding_links=(),
        points=np.zeros((4, 3)),
        caging=True,
        d_h=0.01 + 0.001 * index,
        max_penetration=0.0,
    )
    names = list(GRAVITY_DIRECTIONS)
    validation = GraspValidation(
        holds={n: k < held for k, n in enumerate(names)},
        translation_m=dict.fromkeys(names, 0.0),
        rotation_rad=dict.fromkeys(names, 0.0),
        extracted=extracted,
        extraction_translation_m=0.0,
        extraction_rotation_rad=0.0,
        extraction_travel_m=0.1 if extracted else 0.0,
    )
    return ValidatedGrasp(trial, dict.fromkeys(ALL_JOINT_NAMES, 0.0), (0,) * 7, validation)


def _verdict(grasps: list[ValidatedGrasp], mass: float = 0.3) -> tuple[str, tuple]:
    templates = choose_templates(grasps, keep=20, standoff_m=0.05, component="P")
    return validation_stats(grasps, templates, mass, 1.0).verdict, templates


def test_only_extracting_grasps_are_offered_ranked_by_directions_held() -> None:
    grasps = [_grasp(0, False, 6), _grasp(1, True, 4), _grasp(2, True, 6), _grasp(3, False, 0)]
    _, templates = _verdict(grasps)
    assert [t.trial_index for t in templates] == [2, 1]


def test_three_extracting_ats_holding_in_four_directions_meet_the_target() -> None:
    grasps = [_grasp(i, True, 4 + i % 3) for i in range(3)] + [_grasp(9, False, 6)]
    verdict, templates = _verdict(grasps)
    assert len(templates) == 3 and verdict.startswith("meets target")
    assert "3 of 4 validated candidates extract it (75%)" in verdict


def test_two_ats_or_a_weak_top_three_are_below_target() -> None:
    verdict, _ = _verdict([_grasp(0, True, 6), _grasp(1, True, 6)])
    assert verdict.startswith("BELOW target")  # only two ATs
    verdict, _ = _verdict([_grasp(0, True, 6), _grasp(1, True, 6), _grasp(2, True, 3)])
    assert verdict.startswith("BELOW target") and "6, 6, 3 of 6" in verdict


def test_no_extracting_grasp_means_no_at_and_says_so() -> None:
    verdict, templates = _verdict([_grasp(0, False, 6)], mass=2.4)
    assert templates == () and verdict.startswith("BELOW target: none of 1")
