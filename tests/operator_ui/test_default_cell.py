"""The shipped default cell works: the arm reaches at least half of each shipped part's ATs
(those the console generates for the cell's hand mounting), and the console generates and
teleoperates for that mounting."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from mapping.arm_kinematics import ArmKinematics
from mapping.reachability import ReachabilityChecker
from operator_ui.cell import default_cell_path, load
from server.core.settings import Settings
from server.jobs.reachability import check_templates
from server.teleop.wrist_setup import wrist_parts
from sim import appliance as appliance_data
from sim import at_file
from sim.scene_spec import appliance_scene_specs

CELL = load(default_cell_path())
ATS = Path(__file__).resolve().parent.parent / "data" / "default_cell_ats.json"


def test_the_default_cell_reaches_at_least_half_of_each_parts_ats() -> None:
    appliance = appliance_data.load(CELL.appliance_path)
    specs = {s.component: s for s in appliance_scene_specs(appliance)}
    checker = ReachabilityChecker(CELL.tool0_T_palm)
    offered = 0
    for at_set in at_file.load(ATS):
        spec = specs[at_set.component]
        assert at_set.mesh_sha256 == spec.mesh_sha256, f"{ATS} is stale for {spec.component}"
        if not at_set.templates:
            continue  # C: no grasp of this hand holds it (the set's verdict says so)
        results = check_templates(spec, CELL, at_set.templates, checker)
        reachable = sum(r.reachable for r in results)
        offered += len(results)
        assert reachable >= len(results) / 2, (at_set.component, [r.reason for r in results])
    assert offered >= 6  # A and B both have ATs


def test_the_robot_view_draws_the_hand_at_the_cells_mounting() -> None:
    import viser

    from operator_ui.scene import ConsoleScene

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        scene = ConsoleScene(
            server, appliance_data.load(CELL.appliance_path), CELL, lambda *_: None, lambda *_: None
        )
        q = CELL.home_arm_positions
        palm = ArmKinematics(tool0_T_tool=CELL.tool0_T_palm).forward(q, tool=True)
        np.testing.assert_allclose(
            scene.update_robot(q, (0,) * 7), CELL.vis_T_base @ palm, atol=1e-6
        )
    finally:
        server.stop()


@pytest.mark.parametrize("custom", [True, False])
def test_teleoperation_solves_for_the_cells_mounting(custom: bool) -> None:
    """The wrist channel's IK and clutch anchor use the mounting given (the console passes its
    cell's), or the package default."""
    from mapping.arm_kinematics import base_T_palm

    mounting = CELL.tool0_T_palm if custom else None
    tracking, channel = wrist_parts(Settings(camera_driver="demo"), mounting)
    parts = tracking.channel_parts  # the tracking process builds its wrist channel from them
    assert parts is not None and channel is tracking.channel
    q = np.asarray(CELL.home_arm_positions)
    want = ArmKinematics(tool0_T_tool=mounting).forward(q, tool=True) if custom else base_T_palm(q)
    np.testing.assert_allclose(parts.ik.forward(q), want, atol=1e-12)
    np.testing.assert_allclose(parts.base_T_palm(q), want, atol=1e-12)  # the clutch's anchor
    assert custom == (np.abs(want - base_T_palm(q)).max() > 0.01)  # the two really differ
