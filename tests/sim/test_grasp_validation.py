"""Dynamic validation on constructed grasps whose outcome is known."""

from __future__ import annotations

import numpy as np
import trimesh

from sim.generation import default_hand_urdf
from sim.grasp_command import commanded_joints, joint_vector, pulses_for
from sim.grasp_trial import TrialConfig, run_trial
from sim.grasp_validation import GRAVITY_DIRECTIONS, PartSpec, ValidationScene
from sim.hand_spec import ALL_JOINT_NAMES
from sim.physics_scene import GraspScene, MeshBody
from sim.sampling_region import PalmSample
from sim.transforms import se3

PALM_DOWN = np.diag([1.0, -1.0, -1.0])
SIZE = 0.05


def _part() -> MeshBody:
    box = trimesh.creation.box((SIZE, SIZE, SIZE))
    return MeshBody(box.vertices, box.faces, np.eye(4))


def _validation_scene(mass: float = 0.1) -> ValidationScene:
    part = PartSpec(_part(), mass, np.zeros(3), np.array([0.0, 0.0, 1.0]))
    return ValidationScene(default_hand_urdf(), part)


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
    assert 0.75 <= validation.robustness <= 1.0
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


def test_extraction_first_gives_the_full_result_only_for_a_grasp_that_extracts() -> None:
    """`validate_if_extracted` (the retry's order: extraction, then the gravity tests) equals
    `validate` on a grasp that extracts the part, and gives None where `validate` finds no
    extraction: the same grasp of a 1 kg cube (it holds it in some directions but cannot pull it
    out) and an open hand 5 cm away."""
    world_T_palm, contact = _wrapping_grasp()
    grasp = (world_T_palm, joint_vector(contact), joint_vector(commanded_joints(contact, 0.25)))
    light, heavy = _validation_scene(0.1), _validation_scene(1.0)
    full = light.validate(*grasp)
    assert full.extracted and light.validate_if_extracted(*grasp) == full
    too_heavy = heavy.validate(*grasp)
    assert not too_heavy.extracted and too_heavy.directions_held > 0
    assert too_heavy.settle_translation_m < 0.02  # seated: it fails in the extraction itself
    assert heavy.validate_if_extracted(*grasp) is None
    away = se3(PALM_DOWN, [0.0, 0.0, SIZE / 2 + 0.05])
    open_hand = np.zeros(len(ALL_JOINT_NAMES))
    assert light.validate_if_extracted(away, open_hand, open_hand) is None
