"""Appliance registration: a known pose from noisy touched points, refusals, the pointer tip."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mapping.arm_ik import ArmIK, IKConfig
from mapping.arm_kinematics import SDA5F_PALM_KINEMATICS
from mapping.registration import (
    POINTER_TIP_IN_PALM,
    RegistrationError,
    pointer_tip_in_world,
    register_appliance,
)
from sim.arm_chain import robot_base_T_torso
from sim.arm_urdf import tool0_T_palm
from sim.transforms import invert, rotation_angle_between, se3

# The microwave casing's corners (appliance frame: bottom centre, 520 x 380 x 300 mm).
CORNERS = np.array(list(itertools.product((-0.26, 0.26), (-0.19, 0.19), (0.0, 0.30))))
TRUE_POSE = se3(
    Rotation.from_euler("xyz", [2.0, -1.0, -88.0], degrees=True).as_matrix(), [0.56, 0.02, 0.61]
)

LINE = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0], [0.3, 0.0, 0.0]])


def _world(points: np.ndarray, pose: np.ndarray = TRUE_POSE) -> np.ndarray:
    return points @ pose[:3, :3].T + pose[:3, 3]


@pytest.mark.parametrize("seed", range(5))
def test_known_pose_is_recovered_from_noisy_points(seed: int) -> None:
    rng = np.random.default_rng(seed)
    chosen = CORNERS[rng.choice(len(CORNERS), 6, replace=False)]
    noisy = _world(chosen) + rng.normal(0.0, 0.001, chosen.shape)  # 1 mm per axis
    registration = register_appliance(chosen, noisy)
    pose = registration.world_T_appliance
    assert np.linalg.norm(pose[:3, 3] - TRUE_POSE[:3, 3]) < 0.002
    assert math.degrees(rotation_angle_between(pose, TRUE_POSE)) < 0.5
    # The residuals are what is left of the noise: about 1.4 mm RMS for 1 mm per axis.
    assert 0.0003 < registration.rms < 0.003
    assert registration.residuals.shape == (6,)
    assert "6 points" in registration.summary()


def test_three_exact_points_fit_exactly() -> None:
    chosen = CORNERS[[0, 2, 5]]
    registration = register_appliance(chosen, _world(chosen))
    np.testing.assert_allclose(registration.world_T_appliance, TRUE_POSE, atol=1e-9)
    assert registration.max_residual < 1e-9


def test_a_wrongly_touched_point_shows_in_its_residual() -> None:
    chosen = CORNERS[:6]
    world = _world(chosen)
    world[4] += [0.0, 0.0, 0.02]  # 20 mm off
    residuals = register_appliance(chosen, world).residuals
    assert int(np.argmax(residuals)) == 4 and residuals[4] > 0.01


@pytest.mark.parametrize(
    ("appliance", "world", "match"),
    [
        (CORNERS[:2], CORNERS[:2], "at least 3 pairs"),
        (LINE, LINE + 0.5, "appliance_points are collinear"),
        (CORNERS[:3], LINE[:3], "world_points are collinear"),
        ([[0, 0, 0]] * 4, [[0, 0, 0]] * 4, "collinear"),
        (CORNERS[:3], CORNERS[:4], "3 appliance points but 4 world points"),
        ([[0, 0, 0], [0.3, 0, 0], [0, math.nan, 0]], CORNERS[:3], "pair 2 is not finite"),
        ([[0, 0], [1, 0], [0, 1]], CORNERS[:3], r"shape \(N, 3\)"),
        ([["a", 0, 0], [1, 0, 0], [0, 1, 0]], CORNERS[:3], "numbers"),
    ],
)
def test_bad_points_are_refused(appliance, world, match: str) -> None:
    with pytest.raises(RegistrationError, match=match):
        register_appliance(appliance, world)


def _pointer_rotation(direction) -> np.ndarray:
    """Palm orientation with the pointer (palm +y) along `direction`, palm +z = world +y."""
    y = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    z = np.array([0.0, 1.0, 0.0])
    return np.stack([np.cross(y, z), y, z], axis=1)


def test_points_touched_with_the_pointer_by_the_arm() -> None:
    # Jog the simulated arm (IK) so that the pointer tip touches each casing corner on the
    # right arm's side within 1 mm, pointing down or forward and down; the tips' FK
    # positions register the appliance as well as typed points would.
    world_T_base = robot_base_T_torso(0.0)
    palm_T_tip = se3(translation=POINTER_TIP_IN_PALM)
    # IK for the pointer tip itself; the tips are then read back through the palm's FK.
    ik = ArmIK(tool_T=tool0_T_palm() @ palm_T_tip, config=IKConfig(restarts=30))
    base_T_world = invert(world_T_base)
    chosen = CORNERS[CORNERS[:, 0] > 0.0]  # appliance +x: the robot's right
    tips = []
    for corner in _world(chosen):
        for direction in ([0.0, 0.0, -1.0], [1.0, 0.0, -1.0]):
            target = base_T_world @ se3(_pointer_rotation(direction), corner)
            result = ik.solve(target, np.zeros(7))
            if result.reachable:
                break
        assert result.reachable, result.reason
        tips.append(pointer_tip_in_world(world_T_base, SDA5F_PALM_KINEMATICS, result.q))
        assert np.linalg.norm(tips[-1] - corner) < 1e-3
    registration = register_appliance(chosen, tips)
    assert np.linalg.norm(registration.world_T_appliance[:3, 3] - TRUE_POSE[:3, 3]) < 0.002
    assert math.degrees(rotation_angle_between(registration.world_T_appliance, TRUE_POSE)) < 0.5
    with pytest.raises(RegistrationError, match="pointer tip"):
        pointer_tip_in_world(world_T_base, SDA5F_PALM_KINEMATICS, result.q, [0.0, math.inf, 0.0])
