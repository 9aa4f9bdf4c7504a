"""Arm FK against PyBullet on the shipped URDF, and the Jacobian against finite differences."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mapping.arm_kinematics import (
    SDA5F_PALM_KINEMATICS,
    ArmKinematics,
    KinematicsError,
    base_T_palm,
    forward,
    jacobian,
)
from sim.arm_chain import ARM_LINKS, TOOL0_LINK
from sim.arm_limits import SDA5F_LIMITS
from sim.arm_urdf import default_arm_urdf_path, tool0_T_palm
from sim.physics_scene import pybullet
from sim.transforms import is_rigid_transform, se3_from_pybullet

LOWER = np.array(SDA5F_LIMITS.lower)
UPPER = np.array(SDA5F_LIMITS.upper)


@pytest.fixture(scope="module")
def bullet_arm():
    client = pybullet.connect(pybullet.DIRECT)
    body = pybullet.loadURDF(
        str(default_arm_urdf_path()), useFixedBase=True, physicsClientId=client
    )
    links = {}
    joints = []
    for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
        info = pybullet.getJointInfo(body, j, physicsClientId=client)
        if info[2] == pybullet.JOINT_REVOLUTE:
            joints.append(j)
        links[info[12].decode()] = j
    yield client, body, joints, links
    pybullet.disconnect(client)


def test_fk_matches_pybullet_on_the_shipped_urdf(bullet_arm) -> None:
    client, body, joints, links = bullet_arm
    assert len(joints) == 7 and TOOL0_LINK in links
    rows = [links[link.link_name] for link in ARM_LINKS] + [links[TOOL0_LINK]]
    rng = np.random.default_rng(0)
    worst_position, worst_rotation = 0.0, 0.0
    for _ in range(100):
        q = rng.uniform(LOWER, UPPER)
        for j, angle in zip(joints, q, strict=True):
            pybullet.resetJointState(body, j, angle, physicsClientId=client)
        states = pybullet.getLinkStates(
            body, rows, computeForwardKinematics=True, physicsClientId=client
        )
        expected = np.array([se3_from_pybullet(state[4], state[5]) for state in states])
        # Every joint frame and tool0, not only the end of the chain.
        actual = ArmKinematics().link_poses(q)
        np.testing.assert_allclose(actual[-1], forward(q), atol=1e-12)
        worst_position = max(
            worst_position, float(np.abs(actual[:, :3, 3] - expected[:, :3, 3]).max())
        )
        worst_rotation = max(
            worst_rotation, float(np.abs(actual[:, :3, :3] - expected[:, :3, :3]).max())
        )
    assert worst_position < 1e-6
    assert worst_rotation < 1e-6


def test_fk_against_pybullet_catches_a_wrong_figure(bullet_arm) -> None:
    # A 1 mm error in one joint origin shows up in the comparison: the check can fail.
    client, body, joints, links = bullet_arm
    shifted = list(ARM_LINKS)
    elbow = shifted[2]
    shifted[2] = dataclasses.replace(elbow, xyz=(elbow.xyz[0] + 0.001, *elbow.xyz[1:]))
    q = np.array([0.3, -0.5, 1.0, 1.2, -0.4, 0.8, 2.0])
    for j, angle in zip(joints, q, strict=True):
        pybullet.resetJointState(body, j, angle, physicsClientId=client)
    state = pybullet.getLinkState(
        body, links[TOOL0_LINK], computeForwardKinematics=True, physicsClientId=client
    )
    expected = se3_from_pybullet(state[4], state[5])
    error = np.linalg.norm(ArmKinematics(shifted).forward(q)[:3, 3] - expected[:3, 3])
    assert error == pytest.approx(0.001, abs=1e-6)


def test_zero_pose_and_palm_tool() -> None:
    q = np.zeros(7)
    # The published offsets summed by hand in the zero pose (torso frame): the upper arm
    # sideways (-y) from the shoulder, the forearm up, tool0 facing up (+z).
    zero = forward(q)
    assert zero[:3, 3] == pytest.approx([0.150, -0.573, 0.7234], abs=1e-9)
    assert zero[:3, 2] == pytest.approx([0.0, 0.0, 1.0], abs=1e-9)
    np.testing.assert_allclose(base_T_palm(q), forward(q) @ tool0_T_palm(), atol=1e-12)
    q = np.array([0.3, -0.5, 1.0, 1.2, -0.4, 0.8, 2.0])
    np.testing.assert_allclose(base_T_palm(q), forward(q) @ tool0_T_palm(), atol=1e-12)
    np.testing.assert_allclose(forward(q, tool0_T_palm()), base_T_palm(q), atol=1e-12)
    assert is_rigid_transform(base_T_palm(q))


def test_link_poses_end_at_tool0() -> None:
    q = np.array([0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7])
    poses = ArmKinematics().link_poses(q)
    assert poses.shape == (8, 4, 4)
    np.testing.assert_allclose(poses[-1], forward(q), atol=1e-12)
    # The S joint turns in place at its mounting on the torso.
    np.testing.assert_allclose(poses[0][:3, 3], ARM_LINKS[0].xyz, atol=1e-12)


@pytest.mark.parametrize("tool", [None, tool0_T_palm()])
def test_jacobian_matches_finite_differences(tool) -> None:
    kinematics = ArmKinematics(tool0_T_tool=tool)
    rng = np.random.default_rng(1)
    h = 1e-6
    for _ in range(20):
        q = rng.uniform(LOWER, UPPER)
        pose = kinematics.base_T_tool(q)
        numeric = np.empty((6, 7))
        for i in range(7):
            dq = np.zeros(7)
            dq[i] = h
            plus, minus = kinematics.base_T_tool(q + dq), kinematics.base_T_tool(q - dq)
            numeric[:3, i] = (plus[:3, 3] - minus[:3, 3]) / (2 * h)
            delta = Rotation.from_matrix(plus[:3, :3] @ minus[:3, :3].T).as_rotvec()
            numeric[3:, i] = delta / (2 * h)
        np.testing.assert_allclose(kinematics.jacobian(q), numeric, atol=1e-7)
        np.testing.assert_allclose(jacobian(q, tool), numeric, atol=1e-7)
        position, rotation, _ = kinematics.tool_pose_and_jacobian(q)
        np.testing.assert_allclose(position, pose[:3, 3], atol=1e-12)
        np.testing.assert_allclose(rotation, pose[:3, :3], atol=1e-12)


def test_palm_kinematics_instance_matches_the_functions() -> None:
    q = np.array([-0.2, 0.4, -1.0, 0.9, 0.3, -0.6, 1.1])
    np.testing.assert_allclose(SDA5F_PALM_KINEMATICS.base_T_tool(q), base_T_palm(q), atol=1e-15)
    np.testing.assert_allclose(
        SDA5F_PALM_KINEMATICS.jacobian(q), jacobian(q, tool0_T_palm()), atol=1e-12
    )


@pytest.mark.parametrize(
    "q", [np.zeros(6), np.zeros(8), [0, 0, 0, np.nan, 0, 0, 0], [np.inf] + [0.0] * 6]
)
def test_bad_joint_angles_are_refused(q) -> None:
    with pytest.raises(KinematicsError, match="joint angles"):
        forward(q)
    with pytest.raises(ValueError):
        jacobian(q)


def test_bad_tool_is_refused() -> None:
    with pytest.raises(KinematicsError, match="tool0_T_tool"):
        ArmKinematics(tool0_T_tool=np.full((4, 4), np.nan))
