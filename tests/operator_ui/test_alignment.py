"""Alignment onto a locked AT: approach-frame errors, finger closure and the stage, on
constructed poses and as properties over random poses (hypothesis), NaN included."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from operator_ui.alignment import GOAL_GRASP, GOAL_PREGRASP, STAGES, alignment
from operator_ui.errors import OperatorUiError
from operator_ui.guidance import FLEXION_ACTUATORS, FLEXION_TOLERANCE_PULSES
from sim.transforms import se3

TARGET = se3(Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix(), [0.4, 0.1, 0.2])
STANDOFF = 0.05
PRESHAPE = (200, 300, 300, 300, 300, 700, 300)
COMMANDED = (1200, 1500, 1600, 1400, 1000, 700, 300)


def _at(pose: np.ndarray, pulses=COMMANDED):
    return alignment(pose, pulses, TARGET, STANDOFF, PRESHAPE, COMMANDED)


def _moved(translation_palm=(0.0, 0.0, 0.0), rotvec=(0.0, 0.0, 0.0)) -> np.ndarray:
    """TARGET moved by `translation_palm` (m, in the target's palm frame) and turned."""
    return TARGET @ se3(Rotation.from_rotvec(rotvec).as_matrix(), translation_palm)


def test_errors_are_in_the_approach_frame() -> None:
    # 30 mm short of the grasp along the approach, 4 mm off to the palm's -x.
    a = _at(_moved((-0.004, 0.0, -0.030)), PRESHAPE)
    np.testing.assert_allclose(a.grasp.position_mm, (4.0, 0.0, 30.0), atol=1e-9)
    np.testing.assert_allclose(a.pregrasp.position_mm, (4.0, 0.0, -20.0), atol=1e-9)
    assert a.grasp.distance_mm == pytest.approx(math.hypot(4.0, 30.0))
    assert a.stage == "approach"


def test_goal_is_the_pregrasp_until_the_palm_is_on_the_approach_line() -> None:
    off_line = _at(_moved((0.05, 0.0, -0.08)), PRESHAPE)
    assert off_line.stage == "approach" and off_line.goal == GOAL_PREGRASP
    assert off_line.current is off_line.pregrasp
    on_line = _at(_moved((0.0, 0.0, -0.03)), PRESHAPE)
    assert on_line.stage == "approach" and on_line.goal == GOAL_GRASP
    assert on_line.current is on_line.grasp


def test_stages_at_the_grasp_pose_follow_the_fingers() -> None:
    assert _at(TARGET, PRESHAPE).stage == "aligned"
    halfway = tuple((p + c) // 2 for p, c in zip(PRESHAPE, COMMANDED, strict=True))
    closing = _at(TARGET, halfway)
    assert closing.stage == "closing"
    index = next(f for f in closing.fingers if f.name == "index")
    assert index.closure == pytest.approx(0.5, abs=0.01) and not index.ok
    grasped = _at(TARGET, COMMANDED)
    assert grasped.stage == "grasped" and all(f.ok for f in grasped.fingers)
    assert all(f.closure == pytest.approx(1.0) for f in grasped.fingers)


def test_finger_tolerance_edge() -> None:
    at_edge = list(COMMANDED)
    at_edge[FLEXION_ACTUATORS[1]] -= FLEXION_TOLERANCE_PULSES
    assert _at(TARGET, at_edge).stage == "grasped"
    at_edge[FLEXION_ACTUATORS[1]] -= 1
    assert _at(TARGET, at_edge).stage == "closing"


def test_as_dict_is_strict_json() -> None:
    d = _at(_moved((0.01, -0.02, -0.04), (0.1, 0.0, 0.0)), PRESHAPE).as_dict()
    back = json.loads(json.dumps(d, allow_nan=False))
    assert back["stage"] in STAGES
    assert [f["name"] for f in back["fingers"]] == ["thumb", "index", "middle", "ring", "pinky"]
    assert back["grasp"]["orientation_deg"] == pytest.approx(math.degrees(0.1))


finite = st.floats(-1.0, 1.0, allow_nan=False)
rotvecs = st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))


@settings(max_examples=60, deadline=None)
@given(st.tuples(finite, finite, finite), rotvecs, rotvecs, st.tuples(finite, finite, finite))
def test_errors_do_not_depend_on_the_world_frame(offset, turn, world_rot, world_shift) -> None:
    """Moving the whole scene (live and target alike) changes nothing in the approach frame."""
    live = _moved(offset, turn)
    world = se3(Rotation.from_rotvec(world_rot).as_matrix(), world_shift)
    here = alignment(live, PRESHAPE, TARGET, STANDOFF, PRESHAPE, COMMANDED)
    there = alignment(world @ live, PRESHAPE, world @ TARGET, STANDOFF, PRESHAPE, COMMANDED)
    np.testing.assert_allclose(here.grasp.position_mm, there.grasp.position_mm, atol=1e-6)
    np.testing.assert_allclose(here.pregrasp.position_mm, there.pregrasp.position_mm, atol=1e-6)
    assert here.grasp.orientation_deg == pytest.approx(there.grasp.orientation_deg, abs=1e-4)
    # The offset was given in the target's frame: the error is exactly its negative.
    np.testing.assert_allclose(here.grasp.position_mm, -1000.0 * np.array(offset), atol=1e-6)
    assert 0.0 <= here.grasp.orientation_deg <= 180.0
    assert here.stage in STAGES


@settings(max_examples=40, deadline=None)
@given(
    st.sampled_from(["live", "target", "pulses", "preshape", "commanded", "standoff"]),
    st.sampled_from([math.nan, math.inf, -math.inf]),
    st.integers(0, 15),
)
def test_non_finite_input_is_a_clear_error(which: str, bad: float, index: int) -> None:
    live, target = _moved((0.0, 0.0, -0.02)).copy(), TARGET.copy()
    pulses, preshape, commanded = (list(p) for p in (PRESHAPE, PRESHAPE, COMMANDED))
    standoff = STANDOFF
    if which == "live":
        live.flat[index] = bad
    elif which == "target":
        target.flat[index] = bad
    elif which == "standoff":
        standoff = bad
    else:
        {"pulses": pulses, "preshape": preshape, "commanded": commanded}[which][index % 7] = bad
    with pytest.raises(OperatorUiError):
        alignment(live, pulses, target, standoff, preshape, commanded)


def test_wrong_lengths_and_negative_standoff_are_refused() -> None:
    with pytest.raises(OperatorUiError):
        alignment(TARGET, COMMANDED[:5], TARGET, STANDOFF, PRESHAPE, COMMANDED)
    with pytest.raises(OperatorUiError):
        alignment(TARGET, COMMANDED, TARGET, -0.01, PRESHAPE, COMMANDED)
