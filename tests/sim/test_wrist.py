"""The wrist generation checks behind the hand: the default flange, and the arm's wrist (flange,
links T and B) behind a cell's hand mounting."""

from __future__ import annotations

import dataclasses

import numpy as np
import trimesh

from sim.arm_urdf import tool0_T_palm
from sim.hand_spec import PALM
from sim.physics_scene import BoxObstacle, GraspScene, MeshBody
from sim.scene_spec import SceneSpec, default_hand_urdf
from sim.transforms import se3
from sim.wrist import DEFAULT_WRIST, arm_wrist

# The palm's back on the tool flange: the tool axis along the palm normal, fingers across it.
PALM_BACK = se3(np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), [0, 0, 0.036])


def _ends(cylinder) -> tuple[np.ndarray, np.ndarray]:
    """The two end centres of a wrist cylinder, palm frame."""
    half = cylinder.palm_T_cylinder[:3, 2] * cylinder.length / 2.0
    centre = cylinder.palm_T_cylinder[:3, 3]
    return centre - half, centre + half


def test_the_arm_wrist_of_the_default_mounting_starts_with_the_default_flange() -> None:
    flange, link_t, link_b = arm_wrist(tool0_T_palm())
    (default,) = DEFAULT_WRIST
    assert (flange.radius, flange.length) == (default.radius, default.length)
    for a, b in zip(_ends(flange), _ends(default), strict=True):
        assert min(np.linalg.norm(a - e) for e in _ends(default)) < 1e-12
        assert min(np.linalg.norm(b - e) for e in _ends(flange)) < 1e-12
    # Links T and B run on back along palm -y, on the axis through the palm's thickness, to
    # joint B 0.198 m behind the tool face (10 mm behind the palm's wrist edge).
    assert (link_t.radius, link_b.radius) == (0.035, 0.04)
    ys = sorted(y for c in (link_t, link_b) for e in _ends(c) for y in [e[1]])
    np.testing.assert_allclose(ys[0], -PALM.length / 2 - 0.01 - 0.198, atol=1e-9)
    for c in (link_t, link_b):
        for end in _ends(c):
            np.testing.assert_allclose(end[[0, 2]], [0.0, -PALM.thickness / 2], atol=1e-9)


def test_the_arm_wrist_of_a_palm_back_mounting_is_behind_the_palm() -> None:
    for cylinder in arm_wrist(PALM_BACK):
        for end in _ends(cylinder):
            np.testing.assert_allclose(end[:2], [0.0, 0.0], atol=1e-9)
            assert end[2] <= -PALM.thickness + 0.01 + 1e-9  # behind the palm's back face


def _far_part() -> MeshBody:
    box = trimesh.creation.box((0.02, 0.02, 0.02))
    return MeshBody(box.vertices + 5.0, box.faces, np.eye(4))


def test_a_wall_behind_the_hand_touches_the_arm_wrist_only() -> None:
    # A wall across palm y = -0.15 m: beyond the flange (to -0.0675 m), across link B.
    wall = BoxObstacle((0.3, 0.01, 0.3), se3(translation=[0.0, -0.15, 0.0]))
    for wrist, touches in ((DEFAULT_WRIST, False), (arm_wrist(tool0_T_palm()), True)):
        scene = GraspScene(default_hand_urdf(), _far_part(), [wall], wrist=wrist)
        try:
            scene.set_wrist_pose(np.eye(4))
            assert scene.wrist_touches_environment() is touches
            scene.set_wrist_pose(None)
            assert not scene.wrist_touches_environment()
        finally:
            scene.close()


def test_the_scene_key_stays_for_the_default_wrist_and_changes_with_another() -> None:
    spec = SceneSpec("X", None, _far_part(), np.zeros(3))
    assert dataclasses.replace(spec, wrist=()).key == spec.key
    assert dataclasses.replace(spec, wrist=arm_wrist(PALM_BACK)).key != spec.key


def test_generate_with_a_bad_cell_file_says_so(tmp_path, caplog) -> None:
    from server.cli.main import main

    out = tmp_path / "ats.json"
    code = main(["generate", "--component", "A", "--cell", str(tmp_path / "none.yaml"),
                 "--out", str(out), "--no-progress"])  # fmt: skip
    assert code == 2 and not out.exists()
    assert "cannot read cell file" in caplog.text
