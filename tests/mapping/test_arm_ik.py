"""ArmIK: FK -> IK -> FK round trips, limits always respected, null-space limit avoidance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from benchmarks.bench_ik import smooth_joint_path
from mapping.arm_ik import ArmIK, IKConfig, IKResult, rotation_log
from mapping.arm_kinematics import KinematicsError, base_T_palm
from sim.arm_limits import SDA5F_LIMITS
from sim.transforms import rotation_angle_between, se3

LOWER = np.array(SDA5F_LIMITS.lower)
UPPER = np.array(SDA5F_LIMITS.upper)
# A reachable seed posture (the palm over the bay with the default mounting, in the old default
# cell with the robot at the world origin).
HOME = np.array([1.45, -1.359, -1.231, -1.099, -0.406, -1.348, 0.041])
IK = ArmIK()


def _inside(q: tuple[float, ...]) -> bool:
    return bool(np.all(np.array(q) >= LOWER) and np.all(np.array(q) <= UPPER))


def limit_margin(q: np.ndarray) -> float:
    """Smallest distance of any joint to its nearer limit, as a share of that joint's range."""
    return float(np.min(np.minimum(q - LOWER, UPPER - q) / (UPPER - LOWER)))


def _check(result: IKResult, target: np.ndarray) -> None:
    assert _inside(result.q)
    reached = base_T_palm(result.q)
    assert result.position_error == pytest.approx(
        float(np.linalg.norm(reached[:3, 3] - target[:3, 3])), abs=1e-9
    )
    assert result.orientation_error == pytest.approx(
        rotation_angle_between(reached, target), abs=1e-6
    )


def test_round_trip_from_perturbed_and_cold_seeds() -> None:
    rng = np.random.default_rng(7)
    outcomes = []
    for k in range(250):
        q_true = rng.uniform(LOWER, UPPER)
        target = base_T_palm(q_true)
        cold = k % 5 == 0  # 50 cold starts from the home pose, 200 warm
        seed = HOME if cold else np.clip(q_true + rng.uniform(-0.3, 0.3, 7), LOWER, UPPER)
        result = IK.solve(target, seed)
        _check(result, target)
        if result.reachable:
            assert result.position_error <= IK.config.position_tolerance
            assert result.orientation_error <= IK.config.orientation_tolerance
            assert result.reason == ""
        else:
            assert result.reason
        outcomes.append(result.reachable)
    # Measured: 250/250 (100 %) with the default config; 4 of the 50 cold starts restarted.
    assert np.mean(outcomes) >= 0.99


def test_warm_start_already_at_the_target_stays_put() -> None:
    q = np.array([0.3, 0.4, -0.2, 1.0, 0.5, 0.7, -0.3])
    result = IK.solve(base_T_palm(q), q)
    assert result.reachable and result.iterations == IK.config.min_iterations
    assert np.abs(np.array(result.q) - q).max() < 0.05


def test_far_target_is_unreachable_with_a_reason() -> None:
    target = se3(np.eye(3), [3.0, 0.0, 0.5])
    result = IK.solve(target, HOME)
    assert not result.reachable
    assert "out of reach" in result.reason
    assert result.restarts == 0
    assert _inside(result.q)
    # The closest q moves the palm towards the target (it also weighs the orientation error).
    home_error = float(np.linalg.norm(base_T_palm(HOME)[:3, 3] - target[:3, 3]))
    assert result.position_error < home_error - 0.1
    assert result.position_error == pytest.approx(
        float(np.linalg.norm(base_T_palm(result.q)[:3, 3] - target[:3, 3])), abs=1e-9
    )


def test_restarts_are_deterministic() -> None:
    target = se3(Rotation.from_rotvec([2.5, 0.0, 0.0]).as_matrix(), [0.0, 0.0, 0.05])
    a, b = IK.solve(target, HOME), IK.solve(target, HOME)
    assert a == b


def test_null_space_keeps_joints_further_from_limits() -> None:
    """Mean limit margin (limit_margin) along a tracked 30 Hz path, with and without it."""
    path = smooth_joint_path(600, 30.0, seed=0)
    without = ArmIK(config=IKConfig(null_space_gain=0.0))
    margins = {}
    for name, solver in (("with", IK), ("without", without)):
        q = path[0].copy()
        values = []
        for q_true in path:
            result = solver.solve(base_T_palm(q_true), q)
            q = np.array(result.q)
            values.append(limit_margin(q))
        margins[name] = float(np.mean(values))
    # Measured on the SDA5F chain: 0.197 with, 0.154 without (share of the joint range to
    # the nearest limit).
    assert margins["with"] > margins["without"] + 0.03


def test_null_space_step_does_not_disturb_the_task() -> None:
    q = np.array([0.5, 0.3, -0.4, 1.1, 0.2, 0.6, 0.4])
    jac = IK.kinematics.jacobian(q)
    step = IK._dls(q, jac, np.zeros(6))  # zero task error: only the secondary task moves q
    assert np.abs(step).max() > 1e-4
    np.testing.assert_allclose(jac @ step, 0.0, atol=1e-12)


FINITE = st.floats(-2.0, 2.0, allow_nan=False)
ANGLE = st.floats(-math.pi, math.pi, allow_nan=False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    position=st.tuples(FINITE, FINITE, FINITE),
    rotvec=st.tuples(ANGLE, ANGLE, ANGLE),
    seed=st.tuples(*[st.floats(-4.0, 4.0, allow_nan=False)] * 7),
)
def test_any_finite_target_gives_q_inside_the_limits(position, rotvec, seed) -> None:
    target = se3(Rotation.from_rotvec(rotvec).as_matrix(), position)
    result = IK.solve(target, np.array(seed))
    _check(result, target)
    assert result.reachable == (
        result.position_error <= IK.config.position_tolerance
        and result.orientation_error <= IK.config.orientation_tolerance
    )
    assert result.reachable or result.reason


BAD = st.sampled_from([math.nan, math.inf, -math.inf])


@settings(max_examples=40, deadline=None)
@given(row=st.integers(0, 3), col=st.integers(0, 3), value=BAD, joint=st.integers(0, 6))
def test_non_finite_target_or_seed_is_refused(row, col, value, joint) -> None:
    target = base_T_palm(HOME)
    target[row, col] = value
    with pytest.raises(ValueError, match="base_T_target must be finite"):
        IK.solve(target, HOME)
    seed = HOME.copy()
    seed[joint] = value
    with pytest.raises(KinematicsError, match="q_seed must be finite"):
        IK.solve(base_T_palm(HOME), seed)


def test_malformed_inputs_are_refused() -> None:
    with pytest.raises(KinematicsError, match="4x4"):
        IK.solve(np.eye(3), HOME)
    with pytest.raises(KinematicsError, match="7 joint angles"):
        IK.solve(np.eye(4), HOME[:6])
    skewed = np.eye(4)
    skewed[0, 1] = 0.3
    with pytest.raises(KinematicsError, match="orthonormal"):
        IK.solve(skewed, HOME)


@pytest.mark.parametrize(
    "field, value",
    [
        ("position_tolerance", 0.0),
        ("orientation_tolerance", math.nan),
        ("max_iterations", 0),
        ("null_space_gain", -1.0),
        ("restarts", -1),
        ("limit_cost", "cubic"),
    ],
)
def test_bad_config_is_refused(field, value) -> None:
    with pytest.raises(KinematicsError, match=field):
        IKConfig(**{field: value})


def test_rotation_log_matches_scipy_including_near_pi() -> None:
    rng = np.random.default_rng(3)
    vectors = [Rotation.random(random_state=rng).as_rotvec() for _ in range(50)]
    vectors += [np.array([math.pi - 1e-6, 0, 0]), np.array([0, 0, 1e-9]), np.zeros(3)]
    axis = np.array([1.0, -2.0, 0.5]) / np.linalg.norm([1.0, -2.0, 0.5])
    vectors.append(axis * (math.pi - 1e-5))
    for v in vectors:
        np.testing.assert_allclose(rotation_log(Rotation.from_rotvec(v).as_matrix()), v, atol=1e-6)
