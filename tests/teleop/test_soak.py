"""A few seconds of benchmarks/soak_teleop.py: every injected failure at least once, and the
safety figures it reports at their targets."""

from __future__ import annotations

from benchmarks.soak_teleop import run_soak


def test_a_short_soak_holds_every_safety_figure() -> None:
    report = run_soak(6.0, seed=3)
    assert report.estops >= 1 and report.camera_freezes >= 1 and report.clutch_toggles >= 1
    assert report.faults_injected == 2 and report.faults_latched == 2, report
    assert report.hand_commands > 20 and report.arm_commands > 20, report
    assert report.commands_from_stale_input == 0, report
    assert report.commands_from_non_finite_input == 0, report
    assert report.commands_out_of_limits == 0, report
    assert report.writes_after_estop == 0, report
    assert report.glove_datagrams_dropped > 0 and report.wrist_observations_non_finite >= 0
    # The freeze is held within the watchdog age plus a cycle on an idle machine (the full
    # soak reports the figure); only a stalled watchdog would take half a second.
    assert report.stale_input_holds >= 1 and report.max_input_to_hold_ms < 500.0, report
    assert report.freezes_not_held == 0, report
    assert report.loops_started == 2  # the hand unplug rebuilt the loop on the same latch
