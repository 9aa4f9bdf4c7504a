"""Distances are true distances: a hand link at a known gap from a meshed part reads that gap in
every query that decides something (PyBullet gives meshes a 1 mm margin unless told not to)."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from scipy.spatial import ConvexHull

from sim.convex_parts import at_most
from sim.grasp_trial import evaluate, precheck
from sim.grasp_trial_types import TrialConfig
from sim.physics_scene import MAX_COMPOUND_CHILDREN, PALM_LINK, BoxObstacle, GraspScene, MeshBody
from sim.scene_spec import default_hand_urdf
from sim.transforms import se3

PALM_DOWN = np.diag([1.0, -1.0, -1.0])  # palm normal (+z) pointing at world -z
SIZE = 0.06


def _scene_with_palm_at_gap(gap: float, as_obstacle: bool = False) -> GraspScene:
    """A 6 cm meshed cube at the origin, the open hand's palm face `gap` m above its top face
    (the part as the grasp target, or as an obstacle of the housing)."""
    cube = trimesh.creation.box((SIZE, SIZE, SIZE))
    body = MeshBody(cube.vertices, cube.faces, np.eye(4))
    far = MeshBody(cube.vertices, cube.faces, se3(None, [5.0, 5.0, 5.0]))
    scene = (
        GraspScene(default_hand_urdf(), far, obstacles=(body,))
        if as_obstacle
        else GraspScene(default_hand_urdf(), body)
    )
    scene.open_hand(0.0, 0.0)
    scene.set_palm_pose(se3(PALM_DOWN, [0.0, 0.0, SIZE / 2 + gap]))
    return scene


@pytest.mark.parametrize("gap", [0.005, 0.001, 0.0003])
def test_palm_distance_to_a_mesh_is_the_true_gap(gap: float) -> None:
    scene = _scene_with_palm_at_gap(gap)
    assert scene.link_distance(PALM_LINK, scene.object_id, 0.02) == pytest.approx(gap, abs=2e-5)
    assert scene.object_overlap() == 0.0
    assert scene.overlaps(0.0) == []


def test_contact_is_real_contact() -> None:
    config = TrialConfig()
    near = _scene_with_palm_at_gap(0.0001)  # 0.1 mm: touching
    contact, *_ = evaluate(near, np.eye(4), np.zeros(3), config)
    assert "palm" in contact
    apart = _scene_with_palm_at_gap(0.0005)  # 0.5 mm: surrounding, not touching
    contact, surrounding, *_ = evaluate(apart, np.eye(4), np.zeros(3), config)
    assert "palm" not in contact and "palm" in surrounding


def test_penetration_depth_is_the_true_depth() -> None:
    scene = _scene_with_palm_at_gap(-0.0004)  # 0.4 mm into the part
    assert scene.object_overlap() == pytest.approx(0.0004, abs=2e-5)
    assert precheck(scene, TrialConfig()) is None  # within the 0.5 mm pre-check tolerance
    deeper = _scene_with_palm_at_gap(-0.0008)
    assert precheck(deeper, TrialConfig()) == "object"


def test_housing_mesh_distances_are_true_too() -> None:
    assert not _scene_with_palm_at_gap(0.0003, as_obstacle=True).touches_environment()
    assert _scene_with_palm_at_gap(-0.0001, as_obstacle=True).touches_environment()
    assert precheck(_scene_with_palm_at_gap(0.0003, as_obstacle=True), TrialConfig()) is None


def test_every_housing_box_is_in_the_world() -> None:
    """PyBullet's compound shapes keep only 16 children: all 20 boxes must still be there."""
    boxes = [BoxObstacle((0.02, 0.02, 0.02), se3(None, [0.2 * i, 0.0, 0.0])) for i in range(20)]
    far = trimesh.creation.box((SIZE, SIZE, SIZE))
    scene = GraspScene(
        default_hand_urdf(), MeshBody(far.vertices, far.faces, se3(None, [5.0, 5.0, 5.0])), boxes
    )
    scene.open_hand(0.0, 0.0)
    for box in boxes:
        top = box.world_T_box[:3, 3] + [0.0, 0.0, 0.01]
        scene.set_palm_pose(se3(PALM_DOWN, top + [0.0, 0.0, 0.0005]))
        assert not scene.touches_environment()
        scene.set_palm_pose(se3(PALM_DOWN, top - [0.0, 0.0, 0.0005]))
        assert scene.touches_environment()


def test_convex_pieces_are_merged_down_to_what_a_compound_holds() -> None:
    rng = np.random.default_rng(0)
    cubes = [trimesh.creation.box((0.01, 0.01, 0.01)) for _ in range(40)]
    pieces = [np.asarray(c.vertices) + rng.uniform(-0.1, 0.1, 3) for c in cubes]
    merged = at_most(pieces, MAX_COMPOUND_CHILDREN)
    assert len(merged) == MAX_COMPOUND_CHILDREN
    planes = [ConvexHull(m).equations for m in merged]  # rows (n, d): n . x + d <= 0 inside
    for piece in pieces:  # every original piece lies inside one merged hull
        assert any(np.all(piece @ e[:, :3].T + e[:, 3] <= 1e-9) for e in planes)
    assert at_most(pieces[:5], MAX_COMPOUND_CHILDREN) == pieces[:5]
