"""The cell placement tool's checks that hold wherever the robot stands: the wrist bound (links
B and T placed from a palm pose; clear where the arm's full check reaches) and the robot's
footprint against the table."""

from __future__ import annotations

import numpy as np
import pytest

from benchmarks import placement_search, wrist_bound
from mapping.reachability import ReachabilityChecker
from operator_ui.cell import default_cell_path, load
from sim import appliance as appliance_data
from sim.arm_collision import ArmCollisionWorld
from sim.scene_spec import appliance_scene_specs
from sim.transforms import invert, se3

CELL = load(default_cell_path())
APPLIANCE = appliance_data.load(CELL.appliance_path)


def _palm(point, fingers, normal) -> np.ndarray:
    """An appliance-frame palm pose: fingers along palm +y, the palm normal along palm +z."""
    y = np.asarray(fingers, dtype=float)
    z = np.asarray(normal, dtype=float)
    return se3(np.stack([np.cross(y, z), y, z], axis=1), point)


@pytest.fixture(scope="module")
def bound():
    (spec,) = appliance_scene_specs(APPLIANCE, ["B"])
    b = wrist_bound.WristBound(spec, CELL)
    yield b
    b.close()


def test_a_wrist_leaving_through_the_opening_is_clear(bound) -> None:
    # Above the bay (open between the cavity wall, x = 0.02 m, and the side, x = 0.26 m), the
    # palm facing down: its back on the tool face, the wrist behind it points straight up.
    clearance, what = bound.clearance(_palm([0.14, 0.0, 0.25], [0, 1, 0], [0, 0, -1]))
    assert clearance == 0.0 and what == ""


def test_a_wrist_through_the_cavity_wall_is_blocked_at_every_t_angle(bound) -> None:
    # In the bay behind part A, the palm facing the side wall: links T and B run back through
    # the cavity wall 12 cm behind the palm, whatever the angle of joint T.
    clearance, what = bound.clearance(_palm([0.14, 0.1, 0.2], [0, 0, -1], [1, 0, 0]))
    assert clearance < -0.01 and "into the housing" in what
    assert what.startswith(("arm link link_6_b", "arm link link_7_t"))


def test_the_robot_footprint_is_kept_off_the_table() -> None:
    # The torso column (r 0.12 m) against a table 5 cm wider than the appliance all round.
    assert placement_search.table_overlap(CELL, APPLIANCE, 0.12, 0.05) < 0.0  # the shipped cell
    under = placement_search.placed(CELL, 0.45, -0.2, 0.0, 0.0)  # the robot under the appliance
    assert placement_search.table_overlap(under, APPLIANCE, 0.12, 0.05) > 0.12
    # Facing the front (appliance -y = world -x, at world x = 0.26 m), the torso axis 45 mm
    # ahead of the base: 1 cm too close, then 1 cm clear.
    edge = 0.45 - 0.19 - 0.05 - 0.12 - 0.045
    touching = placement_search.placed(CELL, edge + 0.01, -0.2, 0.0, 0.0)
    assert placement_search.table_overlap(touching, APPLIANCE, 0.12, 0.05) == pytest.approx(0.01)
    clear = placement_search.placed(CELL, edge - 0.01, -0.2, 0.0, 0.0)
    assert placement_search.table_overlap(clear, APPLIANCE, 0.12, 0.05) == pytest.approx(-0.01)


def test_the_bound_agrees_with_the_full_check_on_a_pose_the_arm_reaches(bound) -> None:
    # 10 cm above the bay's opening, the palm facing down: reached in the shipped cell, and the
    # bound (links B and T alone, any T angle) is clear along the same approach.
    grasp = _palm([0.14, -0.1, 0.40], [0, 1, 0], [0, 0, -1])
    pregrasp = grasp.copy()
    pregrasp[:3, 3] -= 0.05 * grasp[:3, 2]
    base_T_appliance = invert(CELL.appliance_T_base)
    with ArmCollisionWorld.for_scene(
        bound.spec, str(CELL.arm_urdf_path), CELL.appliance_T_base
    ) as world:

        def contact(q: np.ndarray) -> str | None:
            found = world.first_contact(q)
            return None if found is None else found.describe()

        result = ReachabilityChecker(CELL.tool0_T_palm).check(
            base_T_appliance @ pregrasp, base_T_appliance @ grasp, CELL.home_arm_positions,
            contact,
        )  # fmt: skip
    assert result.reachable, result.reason
    for pose in (pregrasp, grasp):
        assert bound.clearance(pose) == (0.0, "")
