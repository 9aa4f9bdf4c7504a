"""The tendon-driven hand in PyBullet: a free hand closes to its limits and rests, a blocked
fingertip presses with tau / r whatever the solver's iteration count, the drive file is checked."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sim.errors import AssetError
from sim.hand_spec import ALL_JOINT_NAMES, FINGERS
from sim.physics_scene import pybullet, quiet_c_output
from sim.scene_spec import default_hand_urdf
from sim.tendon_drive import TendonHand, load_hand_drive

p = pybullet
STEP_S = 1.0 / 240.0
FLEX = [k for k, name in enumerate(ALL_JOINT_NAMES) if "_flex" in name]


def _hand(iterations: int, gravity: bool = True) -> tuple[int, int, dict[str, int], TendonHand]:
    with quiet_c_output():
        client = p.connect(p.DIRECT)
    p.setTimeStep(STEP_S, physicsClientId=client)
    p.setPhysicsEngineParameter(numSolverIterations=iterations, physicsClientId=client)
    p.setGravity(0.0, 0.0, -9.81 if gravity else 0.0, physicsClientId=client)
    hand = p.loadURDF(default_hand_urdf(), useFixedBase=True, physicsClientId=client)
    joints = {
        p.getJointInfo(hand, j, physicsClientId=client)[1].decode(): j
        for j in range(p.getNumJoints(hand, physicsClientId=client))
    }
    drive = TendonHand(p, client, hand, [joints[n] for n in ALL_JOINT_NAMES], load_hand_drive())
    drive.setup()
    return client, hand, joints, drive


def test_the_shipped_drive_gives_every_flexion_joint_the_rated_torque() -> None:
    drive = load_hand_drive()
    torques = drive.flexion_torque_nm()
    assert set(torques) == {j for f in FINGERS for j in f.flex_joint_names}
    expected = drive.flexion.rated_tendon_pull_n * drive.flexion.moment_arm_m
    assert all(t == pytest.approx(expected) for t in torques.values())
    # Fully flexed, no return spring takes more than a tenth of it.
    limits = max(limit for f in FINGERS for limit in f.flex_limits)
    springs = drive.flexion.return_spring_nm_per_rad
    assert max(springs) * limits + drive.flexion.return_spring_preload_nm < 0.1 * expected


@pytest.mark.parametrize("iterations", [50, 300])
def test_a_free_hand_at_rated_pull_closes_to_its_limits_and_rests(iterations: int) -> None:
    client, hand, joints, drive = _hand(iterations)
    indices = [joints[n] for n in ALL_JOINT_NAMES]
    upper = np.array([p.getJointInfo(hand, j, physicsClientId=client)[9] for j in indices])
    target = upper + 1.0  # commanded far past closed: the drives pull at their rated figure
    target[:2] = 0.5 * upper[:2]
    drive.command(target)
    worst_past, history = 0.0, []
    for _ in range(int(3.0 / STEP_S)):
        drive.apply()
        p.stepSimulation(physicsClientId=client)
        q, _ = drive.state()
        worst_past = max(worst_past, float(np.max(q[FLEX] - upper[FLEX])))
        history.append(q)
    p.disconnect(client)
    last = np.array(history[-60:])  # the last 0.25 s
    assert worst_past <= 0.02, worst_past
    assert np.all(np.abs(last[-1][FLEX] - upper[FLEX]) < 0.01), last[-1][FLEX] - upper[FLEX]
    assert np.max(np.ptp(last, axis=0)) < 0.005  # at rest: nothing moved 5 mrad in 0.25 s
    assert np.allclose(last[-1][:2], target[:2], atol=0.01)  # the thumb placement holds


def _fingertip_press(iterations: int) -> tuple[float, float, float]:
    """The index's proximal and middle joints stopped straight, its distal joint driven at rated
    pull against a frictionless plate above the fingertip: (the joint's net drive torque, the
    plate's force on the distal phalanx, the force-weighted lever of its contacts), averaged
    over the last 0.25 s of 2 s."""
    client, hand, joints, drive = _hand(iterations, gravity=False)
    for name in ("index_flex1", "index_flex2"):
        p.changeDynamics(
            hand, joints[name], jointLowerLimit=0.0, jointUpperLimit=0.0, physicsClientId=client
        )
    distal = joints["index_flex3"]
    state = p.getLinkState(hand, distal, computeForwardKinematics=True, physicsClientId=client)
    origin = np.asarray(state[4])
    axis = np.asarray(p.getMatrixFromQuaternion(state[5])).reshape(3, 3)[:, 0]
    plate = p.createMultiBody(
        0.0,
        p.createCollisionShape(
            p.GEOM_BOX, halfExtents=[0.02, 0.005, 0.005], physicsClientId=client
        ),
        -1,
        [origin[0], origin[1] + 0.017, origin[2] + 0.009],
        physicsClientId=client,
    )
    p.changeDynamics(plate, -1, lateralFriction=0.0, physicsClientId=client)
    target = np.zeros(len(ALL_JOINT_NAMES))
    for name in ("index_flex1", "index_flex2", "index_flex3"):
        target[ALL_JOINT_NAMES.index(name)] = 1.5
    drive.command(target)
    k3 = ALL_JOINT_NAMES.index("index_flex3")
    samples = []
    for step in range(int(2.0 / STEP_S)):
        drive.apply()
        p.stepSimulation(physicsClientId=client)
        if step < int(1.75 / STEP_S):
            continue
        force = moment = 0.0
        for contact in p.getContactPoints(hand, plate, physicsClientId=client):
            if contact[3] != distal:
                continue
            normal = np.asarray(contact[7])
            force += contact[9]
            moment += contact[9] * abs(
                float(np.cross(np.asarray(contact[5]) - origin, normal) @ axis)
            )
        samples.append((drive.last_torques[k3], force, moment / force if force else 0.0))
    p.disconnect(client)
    return tuple(float(v) for v in np.mean(samples, axis=0))  # type: ignore[return-value]


@pytest.mark.parametrize("iterations", [50, 300, 1000])
def test_a_blocked_fingertip_presses_with_tau_over_r(iterations: int) -> None:
    torque, force, lever = _fingertip_press(iterations)
    drive = load_hand_drive()
    assert torque > 0.9 * drive.flexion.joint_torque_nm  # the drive pulls at its rating
    assert 0.005 < lever < 0.03
    assert force == pytest.approx(torque / lever, rel=0.05), (torque, force, lever)


def test_a_malformed_drive_file_is_refused_clearly(tmp_path: Path) -> None:
    path = tmp_path / "drive.yaml"
    path.write_text("flexion: {rated_tendon_pull_n: -3}\nthumb_placement: {}\n")
    with pytest.raises(AssetError, match="return_spring|rated_tendon_pull_n"):
        load_hand_drive(path)
    path.write_text("[1, 2]\n")
    with pytest.raises(AssetError, match="sections"):
        load_hand_drive(path)
