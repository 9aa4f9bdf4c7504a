"""SimArm: its generated model, velocity-limited motion, state rate, refusals, hold."""

from __future__ import annotations

import math
import subprocess
import sys
import time
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from assets import asset_path
from drivers.arm import ArmState, JointSegment, JointTarget
from drivers.arm.sim_arm import SimArm, SimArmConfig
from drivers.errors import DriverConfigError, DriverError
from drivers.registry import build_driver, registered_types
from mapping.arm_kinematics import forward
from sim.arm_chain import ARM_JOINT_NAMES
from sim.arm_limits import SDA5F_LIMITS
from sim.arm_urdf import build_arm_urdf, tool0_T_palm
from sim.transforms import is_rigid_transform

REPO = Path(__file__).resolve().parents[2]
TARGET = (0.3, 0.5, -0.2, 1.0, 0.1, -0.4, 0.8)


@pytest.fixture
def arm() -> Iterator[SimArm]:
    with SimArm(SimArmConfig(velocity_scale=1.0)) as driver:
        assert isinstance(driver, SimArm)
        yield driver


def collect(arm: SimArm, duration: float) -> list[ArmState]:
    """Every state the arm publishes during `duration` s."""
    states = [arm.read_state()]
    end = time.monotonic() + duration
    while time.monotonic() < end:
        states.append(arm.wait_for_state(states[-1].stamp, timeout=0.5))
    return states


def peak_speed_ratio(states: list[ArmState]) -> float:
    """Largest |dq/dt| / velocity limit over consecutive states and joints."""
    ratios = [
        abs(qb - qa) / (b.stamp - a.stamp) / vmax
        for a, b in zip(states, states[1:], strict=False)
        for qa, qb, vmax in zip(a.positions, b.positions, SDA5F_LIMITS.velocity, strict=True)
    ]
    return max(ratios)


# -- the model -----------------------------------------------------------------------------


def test_committed_urdf_is_the_generator_output() -> None:
    assert asset_path("arm", "sda5f.urdf").read_text() == build_arm_urdf()


def test_urdf_joints_follow_the_enforced_limits() -> None:
    root = ET.fromstring(build_arm_urdf())
    revolute = [j for j in root.iter("joint") if j.get("type") == "revolute"]
    assert tuple(j.get("name") for j in revolute) == ARM_JOINT_NAMES
    assert [n.split("_")[-1].upper() for n in ARM_JOINT_NAMES] == list(SDA5F_LIMITS.names)
    for i, joint in enumerate(revolute):
        limit = joint.find("limit")
        assert float(limit.get("lower")) == pytest.approx(SDA5F_LIMITS.lower[i], abs=1e-8)
        assert float(limit.get("upper")) == pytest.approx(SDA5F_LIMITS.upper[i], abs=1e-8)
        assert float(limit.get("velocity")) == pytest.approx(SDA5F_LIMITS.velocity[i], abs=1e-8)
    names = [link.get("name") for link in root.iter("link")]
    assert names[0] == "torso_link_b1" and names[-1] == "tool0"


def test_tool0_pose_from_the_model(arm: SimArm) -> None:
    base_T_tool0 = arm.base_T_tool0()
    np.testing.assert_allclose(base_T_tool0, forward(np.zeros(7)), atol=1e-6)
    assert is_rigid_transform(tool0_T_palm())
    # The fingers (palm +y) point out of the tool face (tool0 +z).
    assert tool0_T_palm()[:3, 1] == pytest.approx([0.0, 0.0, 1.0])


# -- registry and lifecycle ----------------------------------------------------------------


def test_registry_builds_the_sim_arm() -> None:
    assert "sim" in registered_types("arm")
    arm = build_driver("arm", {"type": "sim", "rate_hz": 200, "initial_positions": [0.1] * 7})
    assert isinstance(arm, SimArm)
    assert arm.config.initial_positions == (0.1,) * 7
    with pytest.raises(DriverConfigError, match="accepted"):
        build_driver("arm", {"type": "sim", "speed": 2})
    with pytest.raises(DriverConfigError, match="rate_hz"):
        build_driver("arm", {"type": "sim", "rate_hz": 50})
    with pytest.raises(DriverConfigError, match="initial_positions"):
        build_driver("arm", {"type": "sim", "initial_positions": [0.0] * 6 + [4.0]})
    custom = build_driver(
        "arm",
        {"type": "sim", "limits": {"lower": [-1.0] * 7, "upper": [1.0] * 7, "velocity": [1.0] * 7}},
    )
    assert custom.limits.upper == (1.0,) * 7


def test_connect_disconnect_and_context_manager() -> None:
    arm = SimArm()
    assert not arm.is_connected
    with pytest.raises(DriverError, match="no state"):
        arm.read_state()
    with pytest.raises(DriverError, match="not connected"):
        arm.send_joint_target(JointTarget(TARGET))
    with arm as same:
        assert same is arm and arm.is_connected
        state = arm.read_state()
        assert state.positions == (0.0,) * 7 and state.servo_on and state.motion_possible
    assert not arm.is_connected
    arm.disconnect()  # idempotent
    with pytest.raises(DriverError, match="not connected"):
        arm.send_joint_target(JointTarget(TARGET))
    arm.connect()
    arm.connect()  # idempotent
    assert arm.is_connected
    arm.disconnect()


def test_missing_model_fails_to_connect(tmp_path: Path) -> None:
    arm = SimArm(SimArmConfig(urdf=str(tmp_path / "none.urdf")))
    with pytest.raises(DriverError, match="failed to start"):
        arm.connect()
    assert not arm.is_connected


# -- motion --------------------------------------------------------------------------------


def test_target_reached_at_the_velocity_limit(arm: SimArm) -> None:
    t0 = time.monotonic()
    arm.send_joint_target(JointTarget(TARGET))
    expected = SDA5F_LIMITS.min_duration((0.0,) * 7, TARGET)  # velocity_scale = 1
    states = collect(arm, expected + 0.1)
    final = states[-1]
    assert final.positions == pytest.approx(TARGET, abs=1e-9)
    assert not final.in_motion and final.velocities == (0.0,) * 7
    assert any(s.in_motion for s in states)
    arrival = next(s.stamp for s in states if not s.in_motion and s.stamp > t0)
    assert expected - 1e-3 <= arrival - t0 <= expected + 0.1  # never early; late only by load
    ratio = peak_speed_ratio(states)
    assert 0.95 < ratio <= 1.0 + 1e-9, f"peak speed {ratio:.4f} x the limit"


def test_untimed_targets_use_the_velocity_scale() -> None:
    with SimArm(SimArmConfig(velocity_scale=0.5)) as arm:
        arm.send_joint_target(JointTarget((0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0)))
        states = collect(arm, 0.2)
    assert states[-1].positions[1] == pytest.approx(0.2)
    assert 0.45 < peak_speed_ratio(states) <= 0.5 + 1e-9


def test_timed_targets_are_checked_like_motoros(arm: SimArm) -> None:
    goal = (0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(DriverError, match="too fast"):
        arm.send_joint_target(JointTarget(goal, time_from_start=0.01))
    with pytest.raises(DriverError, match="not finite"):
        arm.send_joint_target(JointTarget(goal, time_from_start=math.inf))
    arm.send_joint_target(JointTarget(goal, time_from_start=0.2))
    assert arm.trajectory_time == pytest.approx(0.2)
    with pytest.raises(DriverError, match="after the previous"):
        arm.send_joint_target(JointTarget(goal, time_from_start=0.2))
    states = collect(arm, 0.25)
    assert states[-1].positions == pytest.approx(goal)
    assert peak_speed_ratio(states) == pytest.approx(0.3 / 0.2 / SDA5F_LIMITS.velocity[1], rel=1e-6)
    arm.stop()
    assert arm.trajectory_time == 0.0


@pytest.mark.parametrize(
    "positions, message",
    [
        ((math.nan,) + TARGET[1:], "not finite"),
        (TARGET[:6] + (math.inf,), "not finite"),
        ((SDA5F_LIMITS.upper[0] + 0.01,) + TARGET[1:], "accepted"),
        (TARGET[:3] + (SDA5F_LIMITS.lower[3] - 0.01,) + TARGET[4:], "accepted"),
        (TARGET[:6], "expected 7"),
    ],
)
def test_refused_targets_do_not_move(
    arm: SimArm, positions: tuple[float, ...], message: str
) -> None:
    with pytest.raises(DriverError, match=message):
        arm.send_joint_target(JointTarget(positions))
    states = collect(arm, 0.05)
    assert all(s.positions == (0.0,) * 7 and not s.in_motion for s in states)
    assert arm.trajectory_time == 0.0


def test_state_rate_is_at_least_100_hz(arm: SimArm) -> None:
    states = collect(arm, 0.4)
    stamps = np.array([s.stamp for s in states])
    assert np.all(np.diff(stamps) > 0)
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert rate >= 100.0, f"{rate:.0f} Hz"


def test_stop_and_disconnect_hold_the_position() -> None:
    arm = SimArm(SimArmConfig(velocity_scale=0.2))
    arm.connect()
    arm.send_joint_target(JointTarget(TARGET))
    time.sleep(0.1)
    arm.stop()
    stopped = arm.wait_for_state(time.monotonic(), 0.5).positions
    assert 0.0 < stopped[3] < TARGET[3]
    assert arm.wait_for_state(time.monotonic() + 0.03, 0.5).positions == stopped
    arm.send_joint_target(JointTarget(TARGET))
    time.sleep(0.05)
    arm.disconnect()
    held = arm.read_state()
    assert stopped[3] < held.positions[3] < TARGET[3]
    time.sleep(0.03)
    assert arm.read_state() == held  # no more states after disconnect
    arm.connect()
    try:
        resumed = arm.wait_for_state(time.monotonic(), 0.5)
        assert resumed.positions == pytest.approx(held.positions, abs=1e-6)
        assert not resumed.in_motion
        assert arm.wait_for_state(time.monotonic() + 0.03, 0.5).positions == resumed.positions
    finally:
        arm.disconnect()


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    start=st.lists(st.floats(-3.0, 3.0), min_size=7, max_size=7),
    end=st.lists(st.floats(-3.0, 3.0), min_size=7, max_size=7),
    duration=st.floats(1e-3, 10.0),
    t=st.floats(-1.0, 20.0),
)
def test_segment_stays_between_its_ends(
    start: list[float], end: list[float], duration: float, t: float
) -> None:
    segment = JointSegment(tuple(start), tuple(end), 0.0, duration)
    for a, b, q, v in zip(start, end, segment.position_at(t), segment.velocity_at(t), strict=True):
        assert min(a, b) - 1e-12 <= q <= max(a, b) + 1e-12
        assert abs(v) * duration <= abs(b - a) * (1 + 1e-12)
    assert segment.position_at(duration) == tuple(end)


# -- the end-to-end script -----------------------------------------------------------------


def test_sim_demo_script_exits_0() -> None:
    result = subprocess.run(
        [sys.executable, str(REPO / "scripts" / "sim_demo.py")],
        capture_output=True,
        text=True,
        timeout=30,
        cwd=REPO,
    )
    assert result.returncode == 0, result.stderr
    assert "both targets reached" in result.stderr
