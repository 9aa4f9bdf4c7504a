"""One Euro filter (Casiez, Roussel and Vogel, CHI 2012) for positions, orientations and poses.

A first-order low-pass whose cutoff rises with the signal's speed: jitter is smoothed while the
hand is still (cutoff `min_cutoff_hz`), lag is small when it moves (cutoff grows by `beta` per
unit of speed). Each filter is driven by the samples' own timestamps (s), which must increase.

Orientations are filtered in the tangent space of the rotation group: the step from the previous
filtered orientation to the new sample is a rotation vector (rad), the filter moves a share alpha
along it (the geodesic), and the speed that sets the cutoff is the angular speed in rad/s. This
has no quaternion sign ambiguity and stays a unit rotation without renormalising.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

from mapping.errors import FilterInputError
from sim.transforms import Matrix4, se3


@dataclass(frozen=True)
class OneEuroConfig:
    """min_cutoff_hz: cutoff at rest (Hz); beta: cutoff increase per unit of speed (Hz per m/s
    for positions, Hz per rad/s for orientations); d_cutoff_hz: cutoff of the speed estimate."""

    min_cutoff_hz: float = 1.0
    beta: float = 0.0
    d_cutoff_hz: float = 1.0

    def __post_init__(self) -> None:
        for name in ("min_cutoff_hz", "d_cutoff_hz"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value}")
        if not (math.isfinite(self.beta) and self.beta >= 0):
            raise ValueError(f"beta must be finite and >= 0, got {self.beta}")


def smoothing_factor(dt: float, cutoff_hz: float) -> float:
    """alpha of an exponential low-pass with the given cutoff (Hz) at sample period dt (s)."""
    tau = 1.0 / (2.0 * math.pi * cutoff_hz)
    return 1.0 / (1.0 + tau / dt)


class _Clock:
    """The previous timestamp; rejects non-finite and non-increasing times."""

    def __init__(self) -> None:
        self.last: float | None = None

    def check(self, t: float) -> None:
        """Raise FilterInputError unless `t` is finite and later than the previous sample."""
        if not math.isfinite(t):
            raise FilterInputError(f"filter time must be finite, got {t}")
        if self.last is not None and t <= self.last:
            raise FilterInputError(
                f"filter time must increase: got {t} s after {self.last} s (reset() to restart)"
            )

    def step(self, t: float) -> float | None:
        """dt (s) since the previous sample, None for the first one."""
        self.check(t)
        dt = None if self.last is None else t - self.last
        self.last = t
        return dt


class OneEuroFilter:
    """One Euro filter of a fixed-size vector (e.g. a position in m)."""

    def __init__(self, config: OneEuroConfig | None = None) -> None:
        self.config = config or OneEuroConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next sample passes through unfiltered."""
        self._clock = _Clock()
        self._x: NDArray[np.float64] | None = None
        self._dx: NDArray[np.float64] | None = None

    def __call__(self, t: float, x: ArrayLike) -> NDArray[np.float64]:
        """Filtered value of sample `x` taken at time `t` (s)."""
        value = np.array(x, dtype=np.float64)
        if not np.all(np.isfinite(value)):
            raise FilterInputError(f"filter input must be finite, got {value}")
        if self._x is not None and value.shape != self._x.shape:
            raise FilterInputError(f"filter input shape {value.shape}, expected {self._x.shape}")
        dt = self._clock.step(t)
        if dt is None or self._x is None or self._dx is None:
            self._x, self._dx = value, np.zeros_like(value)
            return value.copy()
        cfg = self.config
        dx = (value - self._x) / dt
        self._dx = self._dx + smoothing_factor(dt, cfg.d_cutoff_hz) * (dx - self._dx)
        cutoff = cfg.min_cutoff_hz + cfg.beta * float(np.linalg.norm(self._dx))
        self._x = self._x + smoothing_factor(dt, cutoff) * (value - self._x)
        return self._x.copy()


class RotationOneEuroFilter:
    """One Euro filter of an orientation, in the tangent space (see the module docstring)."""

    def __init__(self, config: OneEuroConfig | None = None) -> None:
        self.config = config or OneEuroConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the past: the next sample passes through unfiltered."""
        self._clock = _Clock()
        self._rotation: Rotation | None = None
        self._raw: Rotation | None = None
        self._omega = np.zeros(3)

    def __call__(self, t: float, rotation: ArrayLike) -> NDArray[np.float64]:
        """Filtered (3, 3) rotation matrix of sample `rotation` (3x3) taken at time `t` (s)."""
        matrix = np.asarray(rotation, dtype=np.float64)
        if matrix.shape != (3, 3) or not np.all(np.isfinite(matrix)):
            raise FilterInputError(f"rotation must be a finite 3x3 matrix, got {matrix!r}")
        sample = Rotation.from_matrix(matrix)
        dt = self._clock.step(t)
        if dt is None or self._rotation is None or self._raw is None:
            self._rotation = self._raw = sample
            self._omega = np.zeros(3)
            return np.asarray(sample.as_matrix(), dtype=np.float64)
        cfg = self.config
        omega = (self._raw.inv() * sample).as_rotvec() / dt
        self._omega = self._omega + smoothing_factor(dt, cfg.d_cutoff_hz) * (omega - self._omega)
        cutoff = cfg.min_cutoff_hz + cfg.beta * float(np.linalg.norm(self._omega))
        step = (self._rotation.inv() * sample).as_rotvec()
        self._rotation = self._rotation * Rotation.from_rotvec(smoothing_factor(dt, cutoff) * step)
        self._raw = sample
        return np.asarray(self._rotation.as_matrix(), dtype=np.float64)

    def filter_wxyz(self, t: float, wxyz: ArrayLike) -> NDArray[np.float64]:
        """The same for a (w, x, y, z) quaternion (normalised first); returns wxyz with w >= 0."""
        q = np.asarray(wxyz, dtype=np.float64).reshape(4)
        norm = float(np.linalg.norm(q))
        if not (np.all(np.isfinite(q)) and norm > 1e-9):
            raise FilterInputError(f"quaternion must be finite and non-zero, got {q}")
        w, x, y, z = q / norm
        out = Rotation.from_matrix(self(t, Rotation.from_quat([x, y, z, w]).as_matrix())).as_quat()
        result = np.array([out[3], out[0], out[1], out[2]])
        return -result if result[0] < 0 else result


class PoseOneEuroFilter:
    """One Euro filter of a 4x4 pose: its position (m) and its orientation, each with a config."""

    def __init__(
        self, position: OneEuroConfig | None = None, orientation: OneEuroConfig | None = None
    ) -> None:
        self.position = OneEuroFilter(position)
        self.orientation = RotationOneEuroFilter(orientation)

    def reset(self) -> None:
        self.position.reset()
        self.orientation.reset()

    def __call__(self, t: float, pose: ArrayLike) -> Matrix4:
        """Filtered 4x4 pose of sample `pose` taken at time `t` (s)."""
        matrix = np.asarray(pose, dtype=np.float64)
        if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
            raise FilterInputError(f"pose must be a finite 4x4 matrix, got {matrix!r}")
        self.position._clock.check(t)  # before either filter moves: a bad sample changes neither
        rotation = self.orientation(t, matrix[:3, :3])
        return se3(rotation, self.position(t, matrix[:3, 3]))


__all__ = [
    "OneEuroConfig",
    "OneEuroFilter",
    "PoseOneEuroFilter",
    "RotationOneEuroFilter",
    "smoothing_factor",
]
