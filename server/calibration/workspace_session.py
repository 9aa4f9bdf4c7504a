"""Guided workspace calibration: the operator holds their hand at named poses, the console
solves the camera -> arm base transform (mapping/workspace.py).

The robot does not move. Each pose pairs where the operator holds their wrist (tracked, the
mean of `samples` observations) with a palm position around the robot's home palm: the centre,
then `reach` m to the robot's front/back, left/right and up/down. The operator chooses their
own comfortable range for each (e.g. a hand's width to the left): the fit includes a uniform
scale, so that range maps onto the robot's. A pose held unsteadily (spread above
`max_spread`) is refused and asked again.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from drivers.errors import DriverError
from mapping.workspace import WorkspaceCalibration, calibrate, save_calibration
from server.errors import ServerError
from server.teleop.wrist_source import WristSource

# (prompt for the operator, direction in the arm base frame: +x forward, +y left, +z up)
POSES: tuple[tuple[str, tuple[float, float, float]], ...] = (
    ("centre of your working space", (0.0, 0.0, 0.0)),
    ("forward (towards the camera)", (1.0, 0.0, 0.0)),
    ("back (away from the camera)", (-1.0, 0.0, 0.0)),
    ("to your left", (0.0, 1.0, 0.0)),
    ("to your right", (0.0, -1.0, 0.0)),
    ("up", (0.0, 0.0, 1.0)),
    ("down", (0.0, 0.0, -1.0)),
)


class WorkspaceCalibrationError(ServerError, RuntimeError):
    """A pose could not be recorded or the poses do not determine a transform."""


@dataclass(frozen=True)
class RecordedPose:
    label: str
    camera_position: tuple[float, float, float]
    base_position: tuple[float, float, float]
    spread: float  # m, largest distance of a sample from the mean


class WorkspaceCalibrationSession:
    """One pass over POSES; `record()` per pose, then `result()` / `save()`."""

    def __init__(
        self,
        source: WristSource,
        home_palm: NDArray[np.float64],
        reach: float = 0.08,
        samples: int = 15,
        max_spread: float = 0.015,
        timeout: float = 2.0,
    ) -> None:
        """`home_palm`: the palm position (3,) m in the arm base frame the centre maps to."""
        self.source = source
        self.home_palm = np.asarray(home_palm, dtype=np.float64).reshape(3)
        self.reach, self.samples = reach, samples
        self.max_spread, self.timeout = max_spread, timeout
        self.recorded: list[RecordedPose] = []
        self._lock = threading.Lock()

    @property
    def done(self) -> bool:
        return len(self.recorded) >= len(POSES)

    def prompt(self) -> str:
        if self.done:
            return "workspace calibration finished"
        label, _ = POSES[len(self.recorded)]
        return f"pose {len(self.recorded) + 1}/{len(POSES)}: hold your hand {label}, still"

    def base_target(self) -> NDArray[np.float64]:
        """The palm position (m, base frame) the current pose stands for."""
        _, direction = POSES[len(self.recorded)]
        return self.home_palm + self.reach * np.asarray(direction)

    def record(self) -> RecordedPose:
        """Average `samples` tracked wrist positions into the current pose."""
        with self._lock:
            if self.done:
                raise WorkspaceCalibrationError("all poses are recorded")
            positions = []
            while len(positions) < self.samples:
                try:
                    observation = self.source.next_observation(self.timeout)
                except DriverError as e:
                    raise WorkspaceCalibrationError(f"wrist tracking failed: {e}") from e
                if observation is None:
                    raise WorkspaceCalibrationError(
                        f"no wrist seen for {self.timeout:.1f} s: keep the hand in view "
                        f"(rejections: {dict(self.source.rejections)})"
                    )
                positions.append(np.asarray(observation.camera_T_wrist)[:3, 3])
            points = np.array(positions)
            mean = points.mean(axis=0)
            spread = float(np.linalg.norm(points - mean, axis=1).max())
            if spread > self.max_spread:
                raise WorkspaceCalibrationError(
                    f"the hand moved {spread * 100:.1f} cm while recording (at most "
                    f"{self.max_spread * 100:.1f} cm): hold it still and record again"
                )
            label, _ = POSES[len(self.recorded)]
            pose = RecordedPose(label, tuple(mean), tuple(self.base_target()), spread)
            self.recorded.append(pose)
            return pose

    def result(self) -> WorkspaceCalibration:
        """The fitted transform (with scale); WorkspaceCalibrationError if it is degenerate."""
        if len(self.recorded) < 4:
            raise WorkspaceCalibrationError(
                f"{len(self.recorded)} poses recorded; at least 4 (centre and 3 directions)"
            )
        camera = [p.camera_position for p in self.recorded]
        base = [p.base_position for p in self.recorded]
        try:
            return calibrate(
                camera, base, with_scale=True, description="operator-held poses, scaled fit"
            )
        except ValueError as e:
            raise WorkspaceCalibrationError(f"poses do not determine a transform: {e}") from e

    def save(self, path: str | Path) -> WorkspaceCalibration:
        calibration = self.result()
        save_calibration(calibration, Path(path))
        return calibration
