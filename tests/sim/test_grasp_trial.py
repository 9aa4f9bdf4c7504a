"""Full grasp trials in PyBullet on simple scenes with known outcomes."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from sim.grasp_trial import close_fingers, run_trial
from sim.grasp_trial_types import REJECT_HOUSING, TrialConfig
from sim.physics_scene import BoxObstacle, GraspScene, MeshBody
from sim.sampling_region import PalmSample
from sim.scene_spec import default_hand_urdf
from sim.transforms import se3

CONFIG = TrialConfig()
PALM_DOWN = np.diag([1.0, -1.0, -1.0])  # palm z (towards the object) = world -z


def _box_scene(size: float = 0.045, boxes: tuple[BoxObstacle, ...] = ()) -> GraspScene:
    box = trimesh.creation.box((size, size, size))
    return GraspScene(default_hand_urdf(), MeshBody(box.vertices, box.faces, np.eye(4)), boxes)


def _top_grasp(size: float, com_in_palm_xy: tuple[float, float]) -> PalmSample:
    position = -PALM_DOWN[:, :2] @ np.array(com_in_palm_xy)
    position[2] = size / 2 + CONFIG.palm_gap
    return PalmSample(0, se3(PALM_DOWN, position), 0, 500)


def test_top_grasp_of_a_small_box_cages_its_centre() -> None:
    scene = _box_scene()
    result = run_trial(scene, np.eye(4), np.zeros(3), _top_grasp(0.045, (0.015, 0.03)), CONFIG)
    assert not isinstance(result, str)
    assert "palm" in result.contact_links
    assert len(result.contact_links) >= 4  # palm plus fingers stopped on the box
    assert result.caging
    assert 0.0 < result.d_h < 0.045
    assert result.max_penetration <= CONFIG.precheck_object_tolerance + 1e-9
    assert all(0 <= p <= 3000 for p in result.actuation[:5])


def test_palm_far_off_the_com_does_not_cage() -> None:
    scene = _box_scene()
    # COM 12 cm behind the palm's wrist edge: nothing of the hand surrounds it.
    result = run_trial(scene, np.eye(4), np.zeros(3), _top_grasp(0.045, (0.0, -0.12)), CONFIG)
    assert not isinstance(result, str)
    assert not result.caging


def test_pose_starting_inside_the_housing_is_rejected() -> None:
    wall = BoxObstacle((0.4, 0.4, 0.001), se3(None, [0.0, 0.0, 0.035]))  # a sheet through the hand
    scene = _box_scene(boxes=(wall,))
    assert (
        run_trial(scene, np.eye(4), np.zeros(3), _top_grasp(0.045, (0.015, 0.03)), CONFIG)
        == REJECT_HOUSING
    )


def test_fingers_stop_on_a_one_millimetre_sheet_without_tunnelling() -> None:
    # Hand in free space, palm up; a 1 mm steel sheet 40 mm above the fingers' curling path.
    far_box = trimesh.creation.box((0.03, 0.03, 0.03))
    sheet = BoxObstacle((0.2, 0.15, 0.001), se3(None, [0.0, 0.125, 0.04]))
    scene = GraspScene(
        default_hand_urdf(),
        MeshBody(far_box.vertices, far_box.faces, se3(None, [1, 1, 1])),
        (sheet,),
    )
    scene.set_palm_pose(se3(np.diag([1.0, 1.0, 1.0]), [0.0, 0.0, 0.0]))
    scene.open_hand(0.0, 0.0)
    states = close_fingers(scene, CONFIG)
    for finger in ("index", "middle", "ring"):
        assert sum(states[finger].q) < 0.9 * sum(
            (1.5708, 1.7453, 1.3963)
        )  # stopped short of a fist
        assert states[finger].locked_through >= 0  # a phalanx is held by the sheet
    overlaps = [d for _, body, d in scene.overlaps(0.0) if body in scene.environment_ids]
    assert min(overlaps, default=0.0) >= -CONFIG.penetration_tolerance - 1e-9
    # Every fingertip is still below the sheet (z < 0.0395).
    tips = scene.link_centers_world(
        [scene.link_index[f"{f}_distal"] for f in ("index", "middle", "ring", "pinky")]
    )
    assert np.all(tips[:, 2] < 0.0395)


@pytest.mark.parametrize("yaw_pulse", [0, 700])
def test_thumb_yaw_pulse_sets_the_joint(yaw_pulse: int) -> None:
    scene = _box_scene()
    sample = _top_grasp(0.045, (0.015, 0.03))
    sample = PalmSample(0, sample.object_T_palm, yaw_pulse, 0)
    result = run_trial(scene, np.eye(4), np.zeros(3), sample, CONFIG)
    assert not isinstance(result, str)
    assert result.actuation[5] == yaw_pulse
    assert result.joint_positions[0] == pytest.approx(np.radians(50.0) * yaw_pulse / 1500, abs=1e-6)
