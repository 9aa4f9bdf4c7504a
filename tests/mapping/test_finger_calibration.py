"""Guided calibration: synthetic operator postures rebuild the table; coverage and checks."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mapping.default_lut import default_lookup
from mapping.finger_calibration import (
    CalibrationPlan,
    CalibrationState,
    CalibrationStep,
    FingerCalibrationError,
    add_posture,
    add_sample,
    build_lookup,
    finish,
    skip_step,
    start,
    sweep_plan,
    target_pulses,
)
from mapping.finger_lut import HumanPosture, map_glove_to_pulses
from sim.finger_coupling import free_flexion
from sim.hand_spec import FINGER_BY_NAME

LIMITS = FINGER_BY_NAME["index"].flex_limits


def _human(pulse: int) -> np.ndarray:
    """Synthetic operator: a curl that is not the robot's (distal joints lag), rad."""
    s = pulse / 3000
    return np.array([s * 1.4, s**1.5 * 1.6, s**2 * 1.0])


def _run(
    state: CalibrationState, rng: np.random.Generator, noise: float = 0.01
) -> CalibrationState:
    while not state.done:
        step = state.current_step
        for _ in range(state.plan.samples_per_step):
            state = add_posture(state, _human(step.pulse) + rng.normal(0.0, noise, 3))
    return state


def test_calibration_on_synthetic_postures_recovers_the_table() -> None:
    rng = np.random.default_rng(11)
    state = start(sweep_plan(["index_flex"], flex_step=300, samples_per_step=8))
    assert target_pulses(state) == (0,) * 7
    state = _run(state, rng)
    assert target_pulses(state) is None
    tables, report = finish(state)
    table = tables["index_flex"]
    assert table.pulses.tolist() == list(range(0, 3001, 300))
    expected = np.array([_human(p) for p in table.pulses])
    assert np.abs(table.postures - expected).max() < 0.02
    assert report.ok and report.complete and report.issues() == ()
    lut = build_lookup(tables, default_lookup())
    theta = np.zeros((5, 3))
    theta[1] = _human(1500)
    assert map_glove_to_pulses(lut, HumanPosture(theta))[0][1] == 1500
    assert lut.table("middle_flex") == default_lookup().table("middle_flex")


def test_sweep_visits_every_pulse_twice_and_holds_rest_pulses() -> None:
    plan = sweep_plan(["thumb_yaw"], thumb_step=500)
    assert [s.pulse for s in plan.steps] == [0, 500, 1000, 1500, 1000, 500, 0]
    state = start(plan)
    state = skip_step(skip_step(state))
    assert target_pulses(state) == (0, 0, 0, 0, 0, 1000, 0)


def test_samples_from_a_glove_source_use_the_right_input() -> None:
    plan = CalibrationPlan(
        (CalibrationStep("thumb_roll", 0), CalibrationStep("thumb_roll", 1500)),
        samples_per_step=2,
    )
    state = start(plan)
    for rotation in (0.0, 0.02, 1.2, 1.22):
        state = add_sample(state, HumanPosture(np.zeros((5, 3)), 0.5, rotation))
    tables, report = finish(state)
    assert tables["thumb_roll"].postures[:, 0] == pytest.approx([0.01, 1.21])
    assert report.ok
    assert state.recordings[0].spread == pytest.approx(0.01)


def test_posture_recorded_twice_far_apart_is_flagged() -> None:
    rng = np.random.default_rng(5)
    state = start(sweep_plan(["index_flex"], flex_step=1000, samples_per_step=3))
    while not state.done:
        step = state.current_step
        # On the way back down the operator holds pulse 1000 much more curled.
        going_down = state.index > 3
        offset = 0.4 if (going_down and step.pulse == 1000) else 0.0
        for _ in range(3):
            state = add_posture(state, _human(step.pulse) + offset + rng.normal(0, 0.005, 3))
    _, report = finish(state)
    (index,) = report.actuators
    assert [p for p, _ in index.inconsistent] == [1000]
    assert index.inconsistent[0][1] == pytest.approx(0.4 * math.sqrt(3), abs=0.05)
    assert not report.ok and any("recorded twice" in i for i in report.issues())


def test_non_monotonic_curl_is_flagged() -> None:
    steps = tuple(CalibrationStep("ring_flex", p) for p in (0, 1000, 2000, 3000))
    state = start(CalibrationPlan(steps, samples_per_step=1))
    for posture in ((0, 0, 0), (0.6, 0.6, 0.6), (0.3, 0.3, 0.3), (1.5, 1.7, 1.4)):
        state = add_posture(state, posture)
    _, report = finish(state)
    assert report.actuators[0].non_monotonic[0][:2] == (1000, 2000)
    assert report.actuators[0].non_monotonic[0][2] == pytest.approx(0.9)
    # The thumb yaw direction comes from its end points: decreasing abduction is fine.
    steps = tuple(CalibrationStep("thumb_yaw", p) for p in (0, 750, 1500))
    state = start(CalibrationPlan(steps, samples_per_step=1))
    for a in (0.87, 0.45, 0.0):
        state = add_posture(state, [a])
    assert finish(state)[1].ok


def test_coverage_and_missing_steps() -> None:
    state = start(sweep_plan(["pinky_flex"], flex_step=1000, return_sweep=False))
    state = skip_step(state)  # pulse 0 skipped
    for _ in range(2):  # 1000, 2000 recorded
        for _ in range(state.plan.samples_per_step):
            state = add_posture(state, free_flexion(state.current_step.pulse / 3000, LIMITS))
    tables, report = finish(state)  # 3000 never reached
    (pinky,) = report.actuators
    assert pinky.pulses == (1000, 2000)
    assert pinky.coverage == pytest.approx(1 / 3)
    assert pinky.missing == (0, 3000)
    assert not report.complete and not report.ok
    assert "calibration not finished" in report.issues()
    assert tables["pinky_flex"].pulses.tolist() == [1000, 2000]
    # One pulse only: no table, but a report.
    state = start(CalibrationPlan((CalibrationStep("index_flex", 0),), samples_per_step=1))
    tables, report = finish(add_posture(state, (0.0, 0.0, 0.0)))
    assert tables == {} and report.actuators[0].coverage == 0.0


def test_errors() -> None:
    with pytest.raises(FingerCalibrationError, match="at least one step"):
        CalibrationPlan(())
    with pytest.raises(FingerCalibrationError, match=r"steps\[0\]: unknown actuator"):
        CalibrationPlan((CalibrationStep("wrist", 0),))
    with pytest.raises(FingerCalibrationError, match=r"steps\[0\]: pulse 1600 outside"):
        CalibrationPlan((CalibrationStep("thumb_yaw", 1600),))
    with pytest.raises(FingerCalibrationError, match="samples_per_step"):
        CalibrationPlan((CalibrationStep("thumb_yaw", 0),), samples_per_step=0)
    with pytest.raises(FingerCalibrationError, match="repeat_tolerance"):
        CalibrationPlan((CalibrationStep("thumb_yaw", 0),), repeat_tolerance=math.nan)
    with pytest.raises(FingerCalibrationError, match="unknown actuator"):
        sweep_plan(["elbow"])
    state = start(sweep_plan(["index_flex"]))
    with pytest.raises(FingerCalibrationError, match="not finite"):
        add_posture(state, (0.0, math.nan, 0.0))
    with pytest.raises(FingerCalibrationError, match="needs 3 angles"):
        add_posture(state, (0.0, 0.0))
    done = start(CalibrationPlan((CalibrationStep("thumb_yaw", 0),), samples_per_step=1))
    done = add_posture(done, [0.1])
    with pytest.raises(FingerCalibrationError, match="finished"):
        add_posture(done, [0.1])
    with pytest.raises(FingerCalibrationError, match="finished"):
        skip_step(done)
    tables, _ = finish(
        _run(start(sweep_plan(["index_flex"], flex_step=1500)), np.random.default_rng(1))
    )
    with pytest.raises(FingerCalibrationError, match="is for"):
        build_lookup({"ring_flex": tables["index_flex"]}, default_lookup())
