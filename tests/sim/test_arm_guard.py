"""The teleoperation collision guard in the default cell: clear postures pass; an arm link, the
palm or a finger in the housing and a link below the floor are named; a finger closing on a part
stops there; the offered grasps pass; the safety layer holds arm and hand commands on it."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh

from mapping.arm_ik import ArmIK, IKConfig
from mapping.arm_kinematics import ArmKinematics
from mapping.reachability import ReachabilityChecker, shrink_limits
from operator_ui.cell import default_cell_path, load
from server.jobs.reachability import check_templates
from server.safety.limits import EventKind, SafetyLimits
from server.safety.step import Command, Hold, SafetyInputs, SafetyState, step
from sim import appliance as appliance_data
from sim import at_file
from sim.arm_guard import CLOSED_HAND, OPEN_HAND, ArmWorkspaceGuard
from sim.arm_limits import SDA5F_LIMITS
from sim.hand_spec import ACTUATORS, FINGERS, FLEX_PULSE_MAX
from sim.physics_scene import BoxObstacle, MeshBody
from sim.scene_spec import appliance_scene_specs
from sim.transforms import invert, se3

CELL = load(default_cell_path())
APPLIANCE = appliance_data.load(CELL.appliance_path)
PANELS = [BoxObstacle(p.size, p.appliance_T_panel) for p in APPLIANCE.panels]
SPECS = {s.component: s for s in appliance_scene_specs(APPLIANCE)}
PARTS = [s.target for s in SPECS.values()]
FINGER_LINKS = {name for f in FINGERS for name in f.link_names}
HALF_CLOSED = tuple(FLEX_PULSE_MAX // 2 if a.joint is None else 0 for a in ACTUATORS)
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
    """The guard as the console builds it for the default cell."""
    g = ArmWorkspaceGuard.for_appliance(
        str(CELL.arm_urdf_path), CELL.world_T_torso, CELL.world_T_appliance, APPLIANCE,
        CELL.tool0_T_palm,
    )  # fmt: skip
    yield g
    g.close()


def test_clear_postures_pass(guard: ArmWorkspaceGuard) -> None:
    for hand in (None, OPEN_HAND, CLOSED_HAND, HALF_CLOSED):
        assert guard(CELL.home_arm_positions, hand) is None
        assert guard(ABOVE_BAY, hand) is None


def test_links_and_the_palm_in_the_housing_are_named(guard: ArmWorkspaceGuard) -> None:
    inside = guard(IN_THE_BAY)
    assert inside is not None and "arm link link_" in inside and "into the housing" in inside
    palm = guard(PALM_ON_COVER)
    assert palm is not None and palm.startswith("hand link palm") and "into the housing" in palm


def _appliance_T_palm(q: np.ndarray) -> np.ndarray:
    world_T_palm = CELL.world_T_torso @ IK.kinematics.forward(q, tool=True)
    return invert(CELL.world_T_appliance) @ world_T_palm


def _guard_with(panels: list[BoxObstacle], parts: list[MeshBody]) -> ArmWorkspaceGuard:
    return ArmWorkspaceGuard(
        str(CELL.arm_urdf_path), CELL.world_T_torso, CELL.world_T_appliance, panels,
        CELL.tool0_T_palm, parts=parts,
    )  # fmt: skip


def _plate_under_the_fingers(q: np.ndarray) -> BoxObstacle:
    """A 4 mm housing plate across the palm plane 6 cm beyond the finger bases (palm frame
    y = 0.1075 m): the open fingers (9-10 cm long) reach through it, the palm does not."""
    return BoxObstacle((0.2, 0.004, 0.1), _appliance_T_palm(q) @ se3(translation=[0, 0.1075, 0]))


def test_open_fingers_in_the_housing_are_named() -> None:
    g = _guard_with([*PANELS, _plate_under_the_fingers(ABOVE_BAY)], PARTS)
    try:
        reason = g(ABOVE_BAY, OPEN_HAND)
        assert reason is not None and "into the housing" in reason
        assert reason.split()[2] in FINGER_LINKS, reason  # "hand link <finger link> ..."
        assert g(ABOVE_BAY, CLOSED_HAND) is None  # curled up, the fingers clear the plate
        assert g(ABOVE_BAY, None) is not None  # unknown pulses: open and closed both checked
    finally:
        g.close()


def test_a_finger_closing_on_a_part_stops_there() -> None:
    # A 4 cm block in front of the palm, a housing plate inside it: half-closed fingers pass
    # through both when unobstructed, and touch the block before they reach the plate.
    appliance_T_block = _appliance_T_palm(ABOVE_BAY) @ se3(translation=[0.0, 0.10, 0.04])
    box = trimesh.creation.box(extents=(0.10, 0.06, 0.04))
    block = MeshBody(np.asarray(box.vertices), np.asarray(box.faces), appliance_T_block)
    plate = BoxObstacle((0.10, 0.06, 0.004), appliance_T_block)
    without_the_part = _guard_with([*PANELS, plate], [])
    with_the_part = _guard_with([*PANELS, plate], [block])
    try:
        reason = without_the_part(ABOVE_BAY, HALF_CLOSED)
        assert reason is not None and reason.split()[2] in FINGER_LINKS, reason
        assert with_the_part(ABOVE_BAY, HALF_CLOSED) is None
        assert with_the_part(ABOVE_BAY, OPEN_HAND) is None
    finally:
        without_the_part.close()
        with_the_part.close()


def test_the_offered_grasps_pass_the_guard(guard: ArmWorkspaceGuard) -> None:
    """Each reachable AT of the default cell (tests/data), at its grasp joints, with the hand
    open (arriving) and at its commanded pulses (the preload squeezing the part)."""
    checker = ReachabilityChecker(CELL.tool0_T_palm)
    ats = Path(__file__).resolve().parent.parent / "data" / "default_cell_ats.json"
    checked = 0
    for at_set in at_file.load(ats):
        results = check_templates(SPECS[at_set.component], CELL, at_set.templates, checker)
        for template, result in zip(at_set.templates, results, strict=True):
            if result.reachable:
                assert guard(result.arm_q, OPEN_HAND) is None
                assert guard(result.arm_q, template.actuation) is None, template.id
                checked += 1
    assert checked >= 6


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
    def broken(_: tuple[float, ...], __: object) -> str | None:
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


def test_the_safety_layer_holds_a_hand_command_into_the_housing() -> None:
    """The arm still above the bay, the hand opening from closed: the fingers are refused
    before they enter the plate under them, and no emitted hand command puts them there."""
    g = _guard_with([*PANELS, _plate_under_the_fingers(ABOVE_BAY)], PARTS)
    limits = SafetyLimits(arm_guard=g)
    state, now, hand = SafetyState(), 1.0, CLOSED_HAND
    held = False
    try:
        for _ in range(120):
            inputs = SafetyInputs(
                hand_target=OPEN_HAND, input_stamp=now, deadman=True,
                arm_measured=tuple(ABOVE_BAY), hand_measured=hand,
            )  # fmt: skip
            cmd, state, events = step(state, inputs, now, limits)
            if isinstance(cmd, Hold):
                assert cmd.reason is EventKind.WORKSPACE
                assert "hand command refused: hand link" in events[-1].reason
                held = True
            else:
                assert isinstance(cmd, Command) and cmd.hand is not None
                assert g(ABOVE_BAY, cmd.hand) is None
                hand = cmd.hand
            now += 1.0 / 60.0
        assert held and state.count(EventKind.WORKSPACE) > 0
        assert hand[1] > 0  # the index never opened fully
    finally:
        g.close()


def test_a_hand_command_without_an_arm_position_holds(guard: ArmWorkspaceGuard) -> None:
    inputs = SafetyInputs(
        hand_target=OPEN_HAND, input_stamp=1.0, deadman=True, hand_measured=CLOSED_HAND
    )
    cmd, _, events = step(SafetyState(), inputs, 1.0, SafetyLimits(arm_guard=guard))
    assert isinstance(cmd, Hold) and cmd.reason is EventKind.NO_REFERENCE
    assert "no arm position" in events[-1].reason
    cmd, _, _ = step(SafetyState(), inputs, 1.0, SafetyLimits())
    assert isinstance(cmd, Command) and cmd.hand is not None  # no guard: nothing to check
