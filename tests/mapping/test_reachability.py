"""Reachability of constructed ATs: reached (checked by FK and PyBullet), out of reach, an arm
link in the housing, a configuration jump; the stored form."""

from __future__ import annotations

import numpy as np
import pytest

from mapping.arm_kinematics import ArmKinematics, KinematicsError, base_T_palm
from mapping.reachability import Reachability, ReachabilityChecker, ReachabilityConfig
from sim.arm_chain import robot_base_T_torso
from sim.arm_collision import ArmCollisionWorld
from sim.arm_urdf import default_arm_urdf_path, tool0_T_palm
from sim.errors import ArmModelError
from sim.physics_scene import BoxObstacle
from sim.transforms import invert, se3

# A posture well inside the limits: the palm in front of the torso, below the shoulder.
Q_GRASP = np.array([-0.4, 0.7, 0.1, -1.1, 2.4, 1.3, -1.4])
HOME = np.zeros(7)
STANDOFF = 0.05  # m
# The arm base (torso link) in the "appliance" frame of these tests.
APPLIANCE_T_BASE = se3(translation=[-0.5, 0.1, 0.1])

CHECKER = ReachabilityChecker(tool0_T_palm())


def _approach(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    grasp = base_T_palm(q)
    pregrasp = grasp.copy()
    pregrasp[:3, 3] -= STANDOFF * grasp[:3, 2]  # back along the palm normal
    return pregrasp, grasp


@pytest.fixture(scope="module")
def open_world():
    with ArmCollisionWorld(str(default_arm_urdf_path()), APPLIANCE_T_BASE) as world:
        yield world


def _box_around_the_elbow(q: np.ndarray) -> BoxObstacle:
    # A 6 cm box on joint U's origin (the elbow) at the grasp posture, in the appliance frame.
    elbow = APPLIANCE_T_BASE @ ArmKinematics().link_poses(q)[3]
    return BoxObstacle((0.06, 0.06, 0.06), se3(translation=elbow[:3, 3]))


def test_a_reachable_at_is_really_reached(open_world: ArmCollisionWorld) -> None:
    pregrasp, grasp = _approach(Q_GRASP)
    result = CHECKER.check(pregrasp, grasp, HOME, lambda q: _describe(open_world, q))
    assert result.reachable, result.reason
    q = np.array(result.arm_q)
    # The solution puts the palm on the grasp pose (FK) inside the margins ...
    reached = base_T_palm(q)
    assert np.linalg.norm(reached[:3, 3] - grasp[:3, 3]) < 1e-3
    lower, upper = np.array(CHECKER.limits.lower), np.array(CHECKER.limits.upper)
    assert np.all(q >= lower) and np.all(q <= upper)
    # ... and torso_T_tool0 is where PyBullet puts tool0 on the generated URDF.
    np.testing.assert_allclose(result.torso_T_tool0 @ tool0_T_palm(), reached, atol=1e-9)
    open_world.set_joints(q)
    bullet_tool0 = invert(APPLIANCE_T_BASE) @ open_world.link_pose("tool0")
    np.testing.assert_allclose(bullet_tool0, result.torso_T_tool0, atol=1e-6)


def _describe(world: ArmCollisionWorld, q: np.ndarray) -> str | None:
    contact = world.first_contact(q)
    return None if contact is None else contact.describe()


def test_an_at_beyond_the_reach_is_unreachable() -> None:
    pregrasp, grasp = _approach(Q_GRASP)
    far = se3(translation=[2.0, 0.0, 0.0])
    result = CHECKER.check(far @ pregrasp, far @ grasp, HOME)
    assert not result.reachable and "out of reach" in result.reason
    assert result.arm_q is None and result.torso_T_tool0 is None


def test_an_arm_link_in_the_housing_makes_the_at_unreachable() -> None:
    pregrasp, grasp = _approach(Q_GRASP)
    box = _box_around_the_elbow(Q_GRASP)
    with ArmCollisionWorld(str(default_arm_urdf_path()), APPLIANCE_T_BASE, [box]) as world:
        # The collision world sees the elbow in the box at the grasp posture ...
        contact = world.first_contact(Q_GRASP)
        assert contact is not None and contact.body == "the housing" and contact.distance < 0
        # ... and so does the whole check, which fails the AT saying which link touches what.
        result = CHECKER.check(pregrasp, grasp, Q_GRASP, lambda q: _describe(world, q))
        assert not result.reachable
        assert "arm link link_" in result.reason and "into the housing" in result.reason
    # The same AT without the box is reachable: the box made the difference.
    assert CHECKER.check(pregrasp, grasp, Q_GRASP).reachable


def test_a_box_the_arm_cannot_avoid_is_reported() -> None:
    # A wall across the approach's start (around the palm's pre-grasp position) blocks every
    # posture: the wrist links are always there.
    pregrasp, grasp = _approach(Q_GRASP)
    tool0 = APPLIANCE_T_BASE @ pregrasp @ invert(tool0_T_palm())
    wall = BoxObstacle((0.12, 0.12, 0.12), se3(translation=tool0[:3, 3]))
    with ArmCollisionWorld(str(default_arm_urdf_path()), APPLIANCE_T_BASE, [wall]) as world:
        result = CHECKER.check(pregrasp, grasp, HOME, lambda q: _describe(world, q))
    assert not result.reachable
    assert "arm link" in result.reason and "the housing" in result.reason


def test_a_configuration_jump_is_reported() -> None:
    # With a tiny allowed joint step every approach step is a "jump": the check must say so.
    checker = ReachabilityChecker(tool0_T_palm(), config=ReachabilityConfig(max_joint_step=1e-4))
    pregrasp, grasp = _approach(Q_GRASP)
    result = checker.check(pregrasp, grasp, HOME)
    assert not result.reachable and "configuration jump" in result.reason


def test_stored_form_round_trip_and_refusals() -> None:
    pregrasp, grasp = _approach(Q_GRASP)
    result = CHECKER.check(pregrasp, grasp, HOME)
    again = Reachability.from_json(result.to_json())
    assert again.reachable and again.arm_q == result.arm_q
    np.testing.assert_allclose(again.torso_T_tool0, result.torso_T_tool0)
    with pytest.raises(KinematicsError, match="malformed"):
        Reachability.from_json({"reachable": True})
    with pytest.raises(KinematicsError, match="7 joint angles"):
        Reachability.from_json({**result.to_json(), "arm_q": [0.0] * 6})
    with pytest.raises(KinematicsError):
        ReachabilityConfig(path_step_m=0.0)


def test_the_collision_world_places_the_arm_like_the_fk_at_a_turned_torso() -> None:
    # The torso turned by 0.7 rad on a robot base standing elsewhere: PyBullet's tool0 on the
    # generated URDF is where robot_base_T_torso and the FK put it.
    world_T_robot = se3(translation=[0.3, -0.2, 0.0])
    world_T_torso = world_T_robot @ robot_base_T_torso(0.7)
    q = Q_GRASP
    with ArmCollisionWorld(str(default_arm_urdf_path()), world_T_torso) as world:
        world.set_joints(q)
        np.testing.assert_allclose(
            world.link_pose("tool0"), world_T_torso @ ArmKinematics().forward(q), atol=1e-6
        )
        np.testing.assert_allclose(world.link_pose("torso_link_b1"), world_T_torso, atol=1e-6)
    np.testing.assert_allclose(robot_base_T_torso(0.0)[:3, 3], [0.045, 0.0, 0.7296])
    with pytest.raises(ArmModelError, match="torso angle"):
        robot_base_T_torso(3.5)
