"""Guidance errors and the aligned cue on constructed poses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from operator_ui.errors import OperatorUiError
from operator_ui.guidance import (
    FLEXION_TOLERANCE_PULSES,
    ORIENTATION_TOLERANCE_RAD,
    POSITION_TOLERANCE_M,
    STAGE_APPROACH,
    STAGE_CLOSE,
    STAGE_COMPLETE,
    STAGE_MOVE_IN,
    GuidanceReadout,
    format_guidance,
    guidance,
    staged_guidance,
)
from sim.transforms import se3

TARGET = se3(Rotation.from_euler("xyz", [0.3, -0.2, 1.1]).as_matrix(), [0.4, 0.1, 0.2])
PULSES = (1200, 1500, 1600, 1400, 1000, 700, 300)


def _offset(translation=(0.0, 0.0, 0.0), rotvec=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The target moved by `translation` (m, vis frame) and turned by `rotvec` (rad, palm frame)."""
    pose = TARGET @ se3(Rotation.from_rotvec(rotvec).as_matrix())
    pose[:3, 3] += translation
    return pose


def test_zero_error_is_aligned() -> None:
    r = guidance(TARGET, PULSES, TARGET, PULSES)
    assert r.position_error_norm == 0.0 and r.orientation_error < 1e-7
    assert r.pulse_error == (0,) * 7
    assert r.aligned and r.position_ok and r.orientation_ok and r.fingers_ok
    assert "ALIGNED" in format_guidance(r)


def test_position_error_points_from_live_to_target() -> None:
    live = _offset(translation=(0.003, -0.004, 0.0))
    r = guidance(live, PULSES, TARGET, PULSES)
    np.testing.assert_allclose(r.position_error, [-0.003, 0.004, 0.0], atol=1e-12)
    assert r.position_error_norm == pytest.approx(0.005)


@pytest.mark.parametrize(("scale", "ok"), [(0.99, True), (1.01, False)])
def test_position_tolerance(scale: float, ok: bool) -> None:
    direction = np.array([1.0, 2.0, -2.0]) / 3.0
    live = _offset(translation=scale * POSITION_TOLERANCE_M * direction)
    r = guidance(live, PULSES, TARGET, PULSES)
    assert r.position_ok is ok and r.aligned is ok and r.orientation_ok and r.fingers_ok


@pytest.mark.parametrize(("scale", "ok"), [(0.99, True), (1.01, False)])
def test_orientation_tolerance(scale: float, ok: bool) -> None:
    axis = np.array([0.0, 0.6, 0.8])
    live = _offset(rotvec=scale * ORIENTATION_TOLERANCE_RAD * axis)
    r = guidance(live, PULSES, TARGET, PULSES)
    assert r.orientation_error == pytest.approx(scale * ORIENTATION_TOLERANCE_RAD)
    assert r.orientation_ok is ok and r.aligned is ok and r.position_ok


@pytest.mark.parametrize("actuator", range(5))
@pytest.mark.parametrize(("delta", "ok"), [(FLEXION_TOLERANCE_PULSES, True), (151, False)])
def test_each_flexion_tolerance(actuator: int, delta: int, ok: bool) -> None:
    for sign in (1, -1):
        live = list(PULSES)
        live[actuator] -= sign * delta
        r = guidance(TARGET, live, TARGET, PULSES)
        assert r.pulse_error[actuator] == sign * delta
        assert r.fingers_ok is ok and r.aligned is ok


def test_thumb_yaw_and_roll_are_reported_not_gating() -> None:
    live = list(PULSES)
    live[5] += 400
    live[6] -= 300
    r = guidance(TARGET, live, TARGET, PULSES)
    assert r.pulse_error[5:] == (-400, 300) and r.aligned
    assert "thumb_yaw | -400" in format_guidance(r)


def test_panel_text() -> None:
    assert "click a ghost" in format_guidance(None)
    live = _offset(translation=(0.02, 0.0, 0.0), rotvec=(0.0, 0.0, math.radians(12)))
    text = format_guidance(guidance(live, [0] * 7, TARGET, PULSES))
    assert "20.0 mm" in text and "12.0°" in text and "ALIGNED" not in text
    assert "index_flex | +1500" in text


def test_bad_inputs_are_rejected() -> None:
    with pytest.raises(OperatorUiError, match="7 pulses"):
        guidance(TARGET, PULSES[:6], TARGET, PULSES)
    with pytest.raises(OperatorUiError, match="rigid"):
        guidance(np.full((4, 4), np.nan), PULSES, TARGET, PULSES)


PRESHAPE = (300, 400, 400, 400, 300, 700, 300)  # same thumb yaw and roll as PULSES


def _staged(live: np.ndarray, pulses) -> GuidanceReadout:
    return staged_guidance(live, pulses, TARGET, 0.05, PRESHAPE, PULSES)


def _behind(distance: float, sideways: float = 0.0) -> np.ndarray:
    pose = TARGET.copy()  # `distance` m back along the palm normal, `sideways` along palm x
    pose[:3, 3] += -distance * TARGET[:3, 2] + sideways * TARGET[:3, 0]
    return pose


def test_two_stage_guidance_follows_the_approach() -> None:
    # Far off the approach line: go to the pre-grasp pose, 5 cm behind the grasp pose.
    far = _staged(_behind(0.05, sideways=0.1), PRESHAPE)
    assert far.stage == STAGE_APPROACH and not far.aligned
    assert far.position_error_norm == pytest.approx(0.1, abs=1e-9)
    # On the line, pre-shaped: move in towards the grasp pose.
    moving = _staged(_behind(0.03), PRESHAPE)
    assert moving.stage == STAGE_MOVE_IN and moving.position_error_norm == pytest.approx(0.03)
    # On the line but with the hand already closed: back to the approach (pre-shape first).
    assert _staged(_behind(0.03), PULSES).stage == STAGE_APPROACH
    # At the grasp pose, still pre-shaped: aligned, close the hand to the commanded pulses.
    closing = _staged(TARGET, PRESHAPE)
    assert closing.stage == STAGE_CLOSE and closing.aligned and not closing.fingers_ok
    assert "close the hand" in format_guidance(closing)
    done = _staged(TARGET, PULSES)
    assert done.stage == STAGE_COMPLETE and "GRASP COMPLETE" in format_guidance(done)


def test_guidance_marks_render_without_emoji() -> None:
    text = format_guidance(_staged(TARGET, PRESHAPE))
    assert "[OK]" in text and "[NO]" in text
    items = [line for line in text.splitlines() if line.startswith("- [")]
    assert [i.split("**")[1] for i in items] == ["Position", "Orientation", "Fingers"]
    assert all(ord(c) < 0x2600 for c in text)  # no emoji: readable without an emoji font
    assert all(ord(ch) < 0x2600 for ch in text)  # no emoji code points
