"""The dex-retargeting comparison: keypoint builder, compare() on a stretch of the demo."""

from __future__ import annotations

import math

import numpy as np
import pytest

from benchmarks import dex_retargeting_compare as dex_compare
from drivers.glove.glove import GloveFrame
from mapping.default_lut import default_lookup


def _frame(theta: np.ndarray) -> GloveFrame:
    return GloveFrame(theta, np.zeros(5), 0.0, 0, 0.0)


def _tip_distances(points: np.ndarray) -> np.ndarray:
    return np.linalg.norm(points[list(dex_compare.TIP_KEYPOINTS)] - points[0], axis=1)


def test_keypoints_open_hand_reaches_farther_than_fist() -> None:
    open_hand = dex_compare.glove_keypoints(_frame(np.zeros((5, 3))))
    fist_theta = np.array([[0.5, 0.8, 0.9]] + [[1.4, 1.65, 1.05]] * 4)
    fist = dex_compare.glove_keypoints(_frame(fist_theta))
    for points in (open_hand, fist):
        assert points.shape == (21, 3)
        assert np.isfinite(points).all()
    np.testing.assert_array_equal(open_hand[0], np.zeros(3))
    assert np.all(_tip_distances(open_hand) > _tip_distances(fist))
    # palm frame: fingers point along +y when open, and curl towards +z (out of the palm)
    assert np.all(open_hand[list(dex_compare.TIP_KEYPOINTS[1:]), 1] > 0.14)
    assert np.all(fist[list(dex_compare.TIP_KEYPOINTS[1:]), 2] > 0.01)


def test_demo_skeleton_matches_axis_default_and_demo_keypoints_finite() -> None:
    frames, skeleton = dex_compare.demo_frames()
    default = dex_compare.HandSkeleton.axis_default()
    np.testing.assert_allclose(skeleton.bases, default.bases)
    np.testing.assert_allclose(skeleton.bones, default.bones)
    for frame in frames[::100]:
        points = dex_compare.glove_keypoints(frame, skeleton)
        assert points.shape == (21, 3) and np.isfinite(points).all()


def test_tip_urdf_adds_fixed_frames_only() -> None:
    text = dex_compare.HAND_URDF.read_text(encoding="utf-8")
    extended = dex_compare.tip_urdf_text(text)
    for name in ("wrist", "thumb_tip", "index_tip", "middle_tip", "ring_tip", "pinky_tip"):
        assert f'name="{name}"' in extended
    assert extended.count('type="revolute"') == text.count('type="revolute"') == 17


def test_compare_figures_finite_and_positive() -> None:
    pytest.importorskip("dex_retargeting")
    frames, skeleton = dex_compare.demo_frames()
    figures = dex_compare.compare(frames[600:650], default_lookup(), skeleton=skeleton)
    for key in ("ours_p50_us", "ours_p99_us", "dex_p50_us", "dex_p99_us", "ratio_p50"):
        value = figures[key]
        assert isinstance(value, float) and math.isfinite(value) and value > 0, (key, value)
    assert figures["ours_p99_us"] >= figures["ours_p50_us"]
    assert figures["dex_p99_us"] >= figures["dex_p50_us"]
    assert figures["dex_retargeting_version"].startswith("0.5")
    assert "dhand5st.urdf" in figures["dex_hand"]
    assert "favours dex" in figures["timing_note"]


def test_compare_reports_missing_package(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(dex_compare, "_dex_modules", lambda: "No module named 'dex_retargeting'")
    frames, _ = dex_compare.demo_frames()
    figures = dex_compare.compare(frames[:5], default_lookup())
    assert figures == {"dex_retargeting": "not installed: No module named 'dex_retargeting'"}
