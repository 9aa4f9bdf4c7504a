"""SE(3) helpers and the sim -> vis mapping T_map = T_base^vis (T_base^sim)^-1."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from mapping.frames import t_map, transform_sim_to_vis
from sim.transforms import (
    invert,
    pybullet_from_se3,
    se3,
    se3_from_pybullet,
    se3_from_wxyz_position,
    wxyz_position_from_se3,
)


def _random_pose(rng: np.random.Generator) -> np.ndarray:
    return se3(Rotation.random(random_state=rng).as_matrix(), rng.uniform(-1, 1, 3))


def test_t_map_sends_the_sim_base_onto_the_vis_base() -> None:
    rng = np.random.default_rng(0)
    sim_T_base, vis_T_base = _random_pose(rng), _random_pose(rng)
    mapping = t_map(vis_T_base, sim_T_base)
    np.testing.assert_allclose(transform_sim_to_vis(mapping, sim_T_base), vis_T_base, atol=1e-12)


def test_t_map_preserves_poses_relative_to_the_base() -> None:
    rng = np.random.default_rng(1)
    sim_T_base, vis_T_base, sim_T_body = _random_pose(rng), _random_pose(rng), _random_pose(rng)
    vis_T_body = transform_sim_to_vis(t_map(vis_T_base, sim_T_base), sim_T_body)
    # The body seen from the base is the same in both worlds.
    np.testing.assert_allclose(
        invert(vis_T_base) @ vis_T_body, invert(sim_T_base) @ sim_T_body, atol=1e-12
    )


def test_quaternion_conventions_round_trip() -> None:
    rng = np.random.default_rng(2)
    pose = _random_pose(rng)
    wxyz, position = wxyz_position_from_se3(pose)
    assert wxyz[0] >= 0
    np.testing.assert_allclose(se3_from_wxyz_position(wxyz, position), pose, atol=1e-12)
    np.testing.assert_allclose(se3_from_pybullet(*pybullet_from_se3(pose)), pose, atol=1e-12)
    np.testing.assert_allclose(invert(pose) @ pose, np.eye(4), atol=1e-12)


def test_fast_quaternion_matches_scipy_on_all_branches() -> None:
    from sim.transforms import quaternion_xyzw_from_rotation

    rng = np.random.default_rng(3)
    rotations = [Rotation.random(random_state=rng) for _ in range(200)]
    rotations += [
        Rotation.from_euler(axis, 179.9, degrees=True) for axis in "xyz"
    ]  # trace < 0 branches
    for rotation in rotations:
        q = np.array(quaternion_xyzw_from_rotation(rotation.as_matrix()))
        expected = rotation.as_quat()
        assert min(np.abs(q - expected).max(), np.abs(q + expected).max()) < 1e-9
