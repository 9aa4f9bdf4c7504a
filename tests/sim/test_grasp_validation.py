"""Dynamic validation on constructed grasps whose outcome is known."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
import trimesh

from sim.grasp_command import commanded_joints, joint_vector, pulses_for
from sim.grasp_trial import run_trial
from sim.grasp_trial_types import TrialConfig
from sim.grasp_validation import ValidationScene
from sim.hand_spec import ALL_JOINT_NAMES
from sim.physics_scene import GraspScene, MeshBody
from sim.sampling_region import PalmSample
from sim.scene_spec import default_hand_urdf
from sim.transforms import se3
from sim.validation_types import GRAVITY_DIRECTIONS, PartSpec, ValidationConfig

PALM_DOWN = np.diag([1.0, -1.0, -1.0])
SIZE = 0.05


def _part() -> MeshBody:
    box = trimesh.creation.box((SIZE, SIZE, SIZE))
    return MeshBody(box.vertices, box.faces, np.eye(4))


def _validation_scene(mass: float = 0.1, config: ValidationConfig | None = None) -> ValidationScene:
    part = PartSpec(_part(), mass, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    return ValidationScene(default_hand_urdf(), part, config=config)


def _wrapping_grasp() -> tuple[np.ndarray, dict[str, float]]:
    """A top grasp of the 5 cm cube (palm on its top face, the cube's far edge just short of the
    knuckles, the thumb rolled towards the fingers), closed to contact by a real trial: every
    finger wraps a side face."""
    scene = GraspScene(default_hand_urdf(), _part())
    position = -PALM_DOWN[:, :2] @ np.array((0.0, 0.02))
    position[2] = SIZE / 2 + TrialConfig().palm_gap
    result = run_trial(
        scene,
        np.eye(4),
        np.zeros(3),
        PalmSample(0, se3(PALM_DOWN, position), 0, 1500),
        TrialConfig(),
    )
    assert not isinstance(result, str) and result.caging
    assert result.fingers_without_contact == ()
    scene.close()
    return result.object_T_palm, dict(zip(ALL_JOINT_NAMES, result.joint_positions, strict=True))


def test_a_wrapping_grasp_holds_and_extracts() -> None:
    world_T_palm, contact = _wrapping_grasp()
    target = commanded_joints(contact, 0.25)
    validation = _validation_scene().validate(
        world_T_palm, joint_vector(contact), joint_vector(target)
    )
    assert validation.extracted, validation
    assert validation.extraction_travel_m > 0.08
    assert validation.directions_held == 6, validation.holds
    assert validation.settle_translation_m < 0.005 and validation.settle_rotation_rad < 0.087
    assert validation.extraction_margin_n is None and validation.robustness_pass_rate is None
    # Without the perturbed runs the robustness is that of the files before them.
    assert validation.robustness == 1.0
    assert pulses_for(target)[:5] > pulses_for(contact)[:5]  # the preload is in the pulses


def test_an_open_hand_five_centimetres_away_holds_nothing() -> None:
    world_T_palm = se3(PALM_DOWN, [0.0, 0.0, SIZE / 2 + 0.05])
    open_hand = np.zeros(len(ALL_JOINT_NAMES))
    validation = _validation_scene().validate(world_T_palm, open_hand, open_hand)
    assert not validation.extracted
    assert validation.extraction_travel_m < 0.01  # the hand left without it
    # Without support the part falls away in every direction but the one pushing it into the
    # palm... which is 5 cm away: it falls in all six.
    assert validation.directions_held == 0, validation.holds
    assert set(validation.holds) == set(GRAVITY_DIRECTIONS)
    assert validation.robustness == 0.0
    assert validation.settle_translation_m > 0.005  # it fell during the squeeze: rejected


def test_extraction_first_gives_the_full_result_only_for_a_grasp_that_extracts() -> None:
    """`validate_if_extracted` equals `validate` on a grasp that extracts the part and gives None
    where `validate` finds no extraction: the same grasp of a 10 kg cube (too heavy for the
    grip) and an open hand 5 cm away."""
    world_T_palm, contact = _wrapping_grasp()
    grasp = (world_T_palm, joint_vector(contact), joint_vector(commanded_joints(contact, 0.25)))
    light, heavy = _validation_scene(0.1), _validation_scene(10.0)
    full = light.validate(*grasp)
    assert full.extracted and light.validate_if_extracted(*grasp) == full
    too_heavy = heavy.validate(*grasp)
    assert not too_heavy.extracted and too_heavy.directions_held == 0
    assert heavy.validate_if_extracted(*grasp) is None
    away = se3(PALM_DOWN, [0.0, 0.0, SIZE / 2 + 0.05])
    open_hand = np.zeros(len(ALL_JOINT_NAMES))
    assert light.validate_if_extracted(away, open_hand, open_hand) is None


def test_the_margin_is_where_the_extraction_stops_succeeding() -> None:
    """The margin of the wrapping grasp of a 2 kg cube: below the 5-weight cap, a short pull
    against it extracts, one against the bisection's next step above it does not; the lighter
    cube extracts against all 5 weights."""
    world_T_palm, contact = _wrapping_grasp()
    grasp = (world_T_palm, joint_vector(contact), joint_vector(commanded_joints(contact, 0.25)))
    config = replace(ValidationConfig(), robustness_runs=0, verdict_grips=())
    light = _validation_scene(0.1, config)
    assert light.characterize(*grasp, light.validate(*grasp)).extraction_margin_n == pytest.approx(
        5 * 0.1 * 9.81
    )
    scene = _validation_scene(2.0, config)
    validation = scene.validate(*grasp)
    assert validation.extracted
    margin = scene.characterize(*grasp, validation).extraction_margin_n
    weight = 2.0 * 9.81
    assert margin is not None and weight <= margin < 5 * weight
    step = (5 - 1) * weight / 2**config.margin_bisections
    settled = scene.squeeze(grasp[0], grasp[1], grasp[2], 1.0)
    state = scene._p.saveState(physicsClientId=scene.client)
    assert scene.short_pull(world_T_palm, settled, margin).extracted
    scene._p.restoreState(stateId=state, physicsClientId=scene.client)
    assert not scene.short_pull(world_T_palm, settled, margin + step + 1e-6).extracted


def test_the_perturbed_runs_are_seeded_and_fail_only_by_their_perturbations() -> None:
    """The same pass rate twice (seeded by the grasp), and every run passes when the
    perturbations are all zero; 16 runs by default."""
    world_T_palm, contact = _wrapping_grasp()
    grasp = (world_T_palm, joint_vector(contact), joint_vector(commanded_joints(contact, 0.25)))
    scene = _validation_scene(0.1)
    validation = scene.validate(*grasp)
    first = scene.characterize(*grasp, validation)
    assert first.robustness_runs == 16 and first.robustness_pass_rate is not None
    assert first.robustness == first.robustness_pass_rate
    assert scene.characterize(*grasp, validation) == first
    still = replace(
        ValidationConfig(),
        robustness_runs=4,
        perturb_palm_m=0.0,
        perturb_palm_rad=0.0,
        perturb_joint_rad=0.0,
        perturb_friction=0.0,
        perturb_mass=0.0,
        perturb_grip=(1.0, 1.0),
    )
    unperturbed = _validation_scene(0.1, still)
    assert unperturbed.characterize(*grasp, validation).robustness_pass_rate == 1.0
