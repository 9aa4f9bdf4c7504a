"""One Euro filters: jitter reduction and lag on synthetic trajectories, input checks."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from mapping.errors import FilterInputError
from mapping.one_euro import (
    OneEuroConfig,
    OneEuroFilter,
    PoseOneEuroFilter,
    RotationOneEuroFilter,
    smoothing_factor,
)
from sim.transforms import rotation_angle_between, se3

RATE = 30.0  # Hz, the camera rate
CONFIG = OneEuroConfig(min_cutoff_hz=1.0, beta=5.0, d_cutoff_hz=1.0)


def _jitter(values: np.ndarray) -> float:
    """RMS of the second difference: the frame-to-frame roughness, independent of slow motion."""
    return float(np.sqrt(np.mean(np.sum(np.diff(values, n=2, axis=0) ** 2, axis=-1))))


def test_smoothing_factor() -> None:
    assert smoothing_factor(1.0, 1e6) == pytest.approx(1.0, abs=1e-5)
    tau = 1 / (2 * np.pi)
    assert smoothing_factor(0.1, 1.0) == pytest.approx(1 / (1 + tau / 0.1))


def test_position_jitter_is_reduced_5x_and_lag_stays_below_80_ms() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(0, 6, 1 / RATE)
    # Still for 2 s, then a 0.2 m/s ramp along x: a wrist holding, then reaching.
    truth = np.zeros((t.size, 3))
    truth[:, 0] = 0.2 * np.clip(t - 2.0, 0, None)
    measured = truth + rng.normal(scale=0.003, size=truth.shape)  # 3 mm of noise
    f = OneEuroFilter(CONFIG)
    out = np.array([f(ti, x) for ti, x in zip(t, measured, strict=True)])
    still = (t > 0.5) & (t < 2.0)
    assert _jitter(out[still]) < _jitter(measured[still]) / 5
    # Lag on the ramp: the filtered x trails the truth by (truth - out) / speed seconds.
    ramp = t > 3.0
    lag = np.mean(truth[ramp, 0] - out[ramp, 0]) / 0.2
    assert 0 <= lag < 0.08


def test_orientation_jitter_is_reduced_4x_and_lag_stays_below_80_ms() -> None:
    rng = np.random.default_rng(1)
    t = np.arange(0, 6, 1 / RATE)
    speed = 1.0  # rad/s about a fixed axis after 2 s
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    angles = speed * np.clip(t - 2.0, 0, None)
    truth = Rotation.from_rotvec(angles[:, None] * axis)
    noise = Rotation.from_rotvec(rng.normal(scale=np.radians(1.5), size=(t.size, 3)))
    measured = noise * truth
    f = RotationOneEuroFilter(OneEuroConfig(min_cutoff_hz=1.0, beta=2.0))
    out = Rotation.from_matrix([f(ti, m) for ti, m in zip(t, measured.as_matrix(), strict=True)])
    still = (t > 0.5) & (t < 2.0)
    assert _jitter(out[still].as_rotvec()) < _jitter(measured[still].as_rotvec()) / 4
    ramp = t > 3.0
    behind = (truth[ramp].inv() * out[ramp]).as_rotvec() @ axis  # rad, negative when lagging
    lag = -np.mean(behind) / speed
    assert 0 <= lag < 0.08


def test_orientation_filter_has_no_sign_flips_and_stays_a_rotation() -> None:
    f = RotationOneEuroFilter(CONFIG)
    for i, angle in enumerate(np.linspace(0, 4 * np.pi, 200)):  # two full turns
        out = f(i / RATE, Rotation.from_rotvec([0, 0, angle]).as_matrix())
        np.testing.assert_allclose(out @ out.T, np.eye(3), atol=1e-9)
    wxyz = f.filter_wxyz(10.0, [-1.0, 0.0, 0.0, 0.0])  # the same rotation as +1
    assert wxyz[0] > 0


def test_first_sample_and_reset_pass_through() -> None:
    steady = OneEuroConfig(min_cutoff_hz=1.0, beta=0.0)
    f = PoseOneEuroFilter(steady, steady)
    pose = se3(Rotation.from_rotvec([0.1, 0.2, 0.3]).as_matrix(), [0.1, 0.2, 0.3])
    np.testing.assert_allclose(f(0.0, pose), pose, atol=1e-12)
    moved = se3(translation=[1.0, 0.0, 0.0])
    assert np.linalg.norm(f(0.1, moved)[:3, 3] - moved[:3, 3]) > 0.1  # filtered: lags
    f.reset()
    np.testing.assert_allclose(f(0.05, moved), moved, atol=1e-12)  # earlier time ok after reset
    assert rotation_angle_between(f(0.1, moved), moved) < 1e-9


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_input_and_time_are_rejected(bad: float) -> None:
    f = OneEuroFilter(CONFIG)
    f(0.0, [0.0, 0.0])
    with pytest.raises(FilterInputError, match="finite"):
        f(1.0, [bad, 0.0])
    with pytest.raises(FilterInputError, match="finite"):
        f(bad, [0.0, 0.0])
    rotation = np.eye(3)
    rotation[0, 1] = bad
    with pytest.raises(FilterInputError, match="finite"):
        RotationOneEuroFilter()(0.0, rotation)
    pose = np.eye(4)
    pose[0, 3] = bad
    with pytest.raises(FilterInputError, match="finite"):
        PoseOneEuroFilter()(0.0, pose)


def test_non_increasing_time_is_rejected_and_leaves_the_state() -> None:
    f = PoseOneEuroFilter(CONFIG, CONFIG)
    f(1.0, np.eye(4))
    for t in (1.0, 0.5):
        with pytest.raises(FilterInputError, match="must increase"):
            f(t, np.eye(4))
    f(1.1, np.eye(4))  # still usable
    vector = OneEuroFilter()
    vector(0.0, [1.0, 2.0])
    with pytest.raises(FilterInputError, match="shape"):
        vector(1.0, [1.0, 2.0, 3.0])
    with pytest.raises(FilterInputError, match="non-zero"):
        RotationOneEuroFilter().filter_wxyz(0.0, [0, 0, 0, 0])


def test_config_is_validated() -> None:
    with pytest.raises(ValueError, match="min_cutoff_hz"):
        OneEuroConfig(min_cutoff_hz=0.0)
    with pytest.raises(ValueError, match="beta"):
        OneEuroConfig(beta=-1.0)
    with pytest.raises(ValueError, match="d_cutoff_hz"):
        OneEuroConfig(d_cutoff_hz=float("nan"))
