"""The hand-follow camera: along the target's approach, both palms in view, never degenerate."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from operator_ui.camera_presets import HAND_FOLLOW_MIN_DISTANCE_M, hand_follow_view
from sim.transforms import se3


def _angle_deg(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(
        np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
    )


@pytest.mark.parametrize("seed", range(12))
def test_looks_along_the_approach_with_both_palms_in_view(seed: int) -> None:
    rng = np.random.default_rng(seed)
    target = se3(Rotation.random(random_state=seed).as_matrix(), rng.uniform(-0.5, 0.5, 3))
    live = target @ se3(Rotation.from_rotvec(rng.normal(0, 0.3, 3)).as_matrix(), (0, 0, -0.15))
    live[:3, 3] += rng.normal(0, 0.05, 3)
    view = hand_follow_view(live, target)
    position, look_at = np.array(view.position), np.array(view.look_at)
    assert np.all(np.isfinite(position)) and np.linalg.norm(look_at - position) >= (
        HAND_FOLLOW_MIN_DISTANCE_M - 1e-9
    )
    forward = look_at - position
    # Not edge-on to "up" (+z), so the camera's roll is defined.
    assert 5.0 < _angle_deg(forward, (0, 0, 1)) < 175.0
    for point in (live[:3, 3], target[:3, 3]):
        assert _angle_deg(forward, point - position) < 30.0  # inside a 60 deg field of view
    approach = target[:3, 2]
    if abs(approach[2]) < 0.7:  # not a (near) vertical approach: looks along it
        assert _angle_deg(forward, approach) < 35.0


def test_without_a_target_it_follows_the_palm_alone() -> None:
    palm = se3(Rotation.from_euler("y", 90, degrees=True).as_matrix(), (0.3, 0.1, 0.4))
    view = hand_follow_view(palm)
    np.testing.assert_allclose(view.look_at, palm[:3, 3])
    assert _angle_deg(np.array(view.look_at) - view.position, palm[:3, 2]) < 25.0
