"""The console generates ATs for its cell's hand mounting: its jobs check the wrist that
mounting puts behind the palm (the flange and the arm's links T and B)."""

from __future__ import annotations

import numpy as np

from sim.wrist import arm_wrist


def test_generation_jobs_check_the_wrist_of_the_cells_mounting(running_app) -> None:
    console = running_app.console
    expected = arm_wrist(console.cell.tool0_T_palm)
    assert len(console.jobs.wrist) == len(expected) == 3
    for got, want in zip(console.jobs.wrist, expected, strict=True):
        assert (got.radius, got.length) == (want.radius, want.length)
        np.testing.assert_allclose(got.palm_T_cylinder, want.palm_T_cylinder, atol=1e-12)
