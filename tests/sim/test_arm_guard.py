"""The teleoperation collision guard in the default cell: clear postures pass, an arm link or
the palm in the housing and a link below the floor are named; the safety layer holds on it."""

from __future__ import annotations

import numpy as np
import pytest

from mapping.arm_ik import ArmIK, IKConfig
from mapping.arm_kinematics import ArmKinematics
from mapping.reachability import shrink_limits
from operator_ui.cell import default_cell_path, load
from server.safety import Command, EventKind, Hold, SafetyInputs, SafetyLimits, SafetyState, step
from sim import appliance as appliance_data
from sim.arm_guard import ArmWorkspaceGuard
from sim.arm_limits import SDA5F_LIMITS
from sim.physics_scene import BoxObstacle
from sim.transforms import invert, se3

CELL = load(default_cell_path())
PANELS = [
    BoxObstacle(p.size, p.appliance_T_panel)
    for p in appliance_data.load(CELL.appliance_path).panels
]
# Postures inside the safety layer's joint bounds (its margin is 0.02 rad).
IK = ArmIK(
    shrink_limits(SDA5F_LIMITS, 0.05),
    config=IKConfig(restarts=30),
    kinematics=ArmKinematics(tool0_T_tool=CELL.tool0_T_palm),
)


def _posture(point, fingers, normal) -> np.ndarray:
    """Joint angles (the IK's closest, reached or not) putting the palm at an appliance-frame
    point with its fingers and palm normal along the given appliance-frame directions."""
    y = np.asarray(fingers, dtype=float) / np.linalg.norm(fingers)
    z = np.asarray(normal, dtype=float)
    z = (z - y * (y @ z)) / np.linalg.norm(z - y * (y @ z))
    world_T_palm = CELL.world_T_appliance @ se3(np.stack([np.cross(y, z), y, z], axis=1), point)
    result = IK.solve(invert(CELL.world_T_torso) @ world_T_palm, CELL.home_arm_positions)
    return np.array(result.q)


ABOVE_BAY = _posture([0.14, -0.1, 0.36], [0, 0, -1], [0, 1, 0])  # fingers down, 6 cm above
# Fingers down inside the bay, the palm facing -x: the wrist behind it reaches into the +x wall.
IN_THE_BAY = _posture([0.14, -0.05, 0.15], [0, 0, -1], [-1, 0, 0])
PALM_ON_COVER = _posture([-0.12, -0.05, 0.30], [0, 0, -1], [0, 1, 0])  # palm across the cover


@pytest.fixture(scope="module")
def guard():
    g = ArmWorkspaceGuard(
        str(CELL.arm_urdf_path), CELL.world_T_torso, CELL.world_T_appliance, PANELS,
        CELL.tool0_T_palm,
    )  # fmt: skip
    yield g
    g.close()


def test_clear_postures_pass(guard: ArmWorkspaceGuard) -> None:
    assert guard(CELL.home_arm_positions) is None
    assert guard(ABOVE_BAY) is None


def test_links_and_the_palm_in_the_housing_are_named(guard: ArmWorkspaceGuard) -> None:
    inside = guard(IN_THE_BAY)
    assert inside is not None and "arm link link_" in inside and "into the housing" in inside
    palm = guard(PALM_ON_COVER)
    assert palm is not None and palm.startswith("palm") and "into the housing" in palm


def test_a_link_below_the_floor_is_named() -> None:
    # A floor raised to 0.95 m (above the shoulder's lowest links at home) catches the arm.
    raised = ArmWorkspaceGuard(
        str(CELL.arm_urdf_path), CELL.world_T_torso, CELL.world_T_appliance, [],
        CELL.tool0_T_palm, floor_z=0.95,
    )  # fmt: skip
    try:
        reason = raised(CELL.home_arm_positions)
        assert reason is not None and "below the floor" in reason
    finally:
        raised.close()


def test_the_safety_layer_holds_a_target_inside_the_housing(guard: ArmWorkspaceGuard) -> None:
    limits = SafetyLimits(arm_guard=guard)
    state, now = SafetyState(), 1.0
    measured = tuple(ABOVE_BAY)
    held = False
    for _ in range(600):
        inputs = SafetyInputs(
            arm_target=tuple(IN_THE_BAY), input_stamp=now, deadman=True,
            arm_measured=measured, hand_measured=(0,) * 7,
        )  # fmt: skip
        cmd, state, events = step(state, inputs, now, limits)
        if isinstance(cmd, Hold):
            assert cmd.reason is EventKind.WORKSPACE
            assert any("into the housing" in e.reason for e in events)
            held = True
        else:
            assert isinstance(cmd, Command) and cmd.arm is not None
            assert guard(cmd.arm) is None  # nothing emitted is inside the housing
            measured = cmd.arm
        now += 1.0 / 60.0
    assert held and state.count(EventKind.WORKSPACE) > 0
    assert np.abs(np.array(measured) - IN_THE_BAY).max() > 0.05  # it never got there


def test_a_failing_guard_holds() -> None:
    def broken(_: tuple[float, ...]) -> str | None:
        raise RuntimeError("physics client gone")

    inputs = SafetyInputs(
        arm_target=(0.01,) * 7, input_stamp=1.0, deadman=True, arm_measured=(0.0,) * 7,
        hand_measured=(0,) * 7,
    )  # fmt: skip
    cmd, state, events = step(SafetyState(), inputs, 1.0, SafetyLimits(arm_guard=broken))
    assert isinstance(cmd, Hold) and cmd.reason is EventKind.WORKSPACE
    assert "guard failed" in events[-1].reason
    cmd, _, _ = step(SafetyState(), inputs, 1.0, SafetyLimits())
    assert isinstance(cmd, Command)  # the same input passes without a guard
