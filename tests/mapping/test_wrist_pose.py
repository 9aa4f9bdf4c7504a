"""PnP on synthetic projections of known points, and the wrist frame built from landmarks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mapping.wrist_pose import PALM_LANDMARKS, solve_pose, solve_wrist_pose, world_T_wrist
from sim.transforms import rotation_angle_between, se3, transform_points

cv2 = pytest.importorskip("cv2")

K = np.array([[600.0, 0.0, 320.0], [0.0, 610.0, 240.0], [0.0, 0.0, 1.0]])
DIST = np.array([0.05, -0.1, 0.001, -0.001, 0.0])


def _project(camera_T_object: np.ndarray, points: np.ndarray) -> np.ndarray:
    rvec, _ = cv2.Rodrigues(camera_T_object[:3, :3])
    pixels, _ = cv2.projectPoints(points, rvec, camera_T_object[:3, 3], K, DIST)
    return pixels.reshape(-1, 2)


def _hand_points(rng: np.random.Generator) -> np.ndarray:
    """21 hand-sized points (m): a spread of about 10 cm with some depth."""
    return rng.uniform([-0.05, -0.08, -0.02], [0.05, 0.02, 0.02], size=(21, 3))


@pytest.mark.parametrize("seed", range(5))
def test_known_pose_is_recovered_to_1_mm_and_0_1_deg(seed: int) -> None:
    rng = np.random.default_rng(seed)
    truth = se3(
        Rotation.from_rotvec(rng.normal(scale=0.5, size=3)).as_matrix(),
        [rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(0.3, 0.8)],
    )
    points = _hand_points(rng)[list(PALM_LANDMARKS)]
    solved = solve_pose(points, _project(truth, points), K, DIST)
    assert solved is not None
    pose, rms = solved
    assert np.linalg.norm(pose[:3, 3] - truth[:3, 3]) < 1e-3
    assert np.degrees(rotation_angle_between(pose, truth)) < 0.1
    assert rms < 1e-3


def test_wrist_pose_from_landmarks_matches_the_projected_wrist_frame() -> None:
    rng = np.random.default_rng(7)
    world = _hand_points(rng)
    camera_T_world = se3(Rotation.from_rotvec([0.2, -0.3, 0.1]).as_matrix(), [0.05, 0.02, 0.5])
    pixels = _project(camera_T_world, world)
    estimate = solve_wrist_pose(world, pixels, K, DIST)
    assert estimate.ok and estimate.reprojection_error_px < 1e-3
    expected = camera_T_world @ world_T_wrist(world)
    np.testing.assert_allclose(estimate.camera_T_wrist, expected, atol=1e-5)


def test_wrist_frame_axes() -> None:
    world = np.zeros((21, 3))
    world[5] = [0.03, 0.08, 0.0]  # index MCP
    world[9] = [0.0, 0.09, 0.0]  # middle MCP
    world[17] = [-0.04, 0.07, 0.0]  # pinky MCP
    frame = world_T_wrist(world)
    np.testing.assert_allclose(frame[:3, :3], np.eye(3), atol=1e-12)  # y to middle, x to index
    np.testing.assert_allclose(transform_points(frame, [[0, 0, 0]]), [[0, 0, 0]])


def test_rejections() -> None:
    rng = np.random.default_rng(3)
    world = _hand_points(rng)
    camera_T_world = se3(translation=[0.0, 0.0, 0.5])
    pixels = _project(camera_T_world, world)
    bad = pixels.copy()
    bad[0] = np.nan
    assert solve_wrist_pose(world, bad, K, DIST).rejection == "non_finite"
    flat = world.copy()
    flat[[5, 9, 17]] = flat[0]
    assert solve_wrist_pose(flat, pixels, K, DIST).rejection == "degenerate_palm"
    noisy = pixels + rng.normal(scale=30.0, size=pixels.shape)
    estimate = solve_wrist_pose(world, noisy, K, DIST, max_reprojection_error_px=5.0)
    assert estimate.rejection == "reprojection_error" and estimate.camera_T_wrist is None
    assert estimate.reprojection_error_px > 5.0
    with pytest.raises(ValueError, match=r"\(21, 3\)"):
        solve_wrist_pose(world[:20], pixels, K, DIST)
