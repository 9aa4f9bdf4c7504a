"""Human workspace -> robot base: camera-to-base calibration and the clutched wrist -> palm map.

Frames: **camera** is OpenCV's optical frame (+x right in the image, +y down, +z along the
optical axis), **wrist** the tracked hand frame of mapping/wrist_pose.py, **base** the arm base
and **palm** the robot hand's palm frame (docs/conventions.md).

Calibration. The operator holds N poses; each pair is the tracked wrist position c_i (camera)
and the robot palm position b_i (base). Umeyama's least-squares similarity (mapping/point_fit.py)

    b_i ~ s R c_i + t,    R, t, s = argmin sum_i |b_i - (s R c_i + t)|^2

gives R, t, s and the residuals |b_i - (s R c_i + t)| (m).

Mapping, with R, t, s that calibration, Q = wrist_R_palm (a fixed rotation offset) and k the
motion scale. A tracked pose camera_T_wrist = (C, c) maps to the human palm pose in the base
frame as (R C Q, s R c + t). `engage(camera_T_wrist_0, base_T_palm_0)` records the anchors
(C_0, c_0) and (A, a). While engaged, for camera_T_wrist = (C, c):

    position   p = a + k s R (c - c_0)                 (human motion since the anchor, scaled
                                                        about the anchor, in the base frame)
    rotation   "relative" (default): (R C C_0^T R^T) A   (the human rotation since the anchor,
               expressed in the base frame, applied to the robot's anchor orientation; Q
               cancels out), or "absolute": R C Q (the palm follows the hand's orientation;
               not anchored, so the orientation may jump at engage).

So at the anchor the target is the robot's own pose (in "relative" mode), and re-engaging
re-anchors without a jump. While disengaged `target()` is None.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.errors import MappingError
from mapping.point_fit import fit_points
from sim.transforms import (
    Matrix4,
    se3,
    se3_from_wxyz_position,
    transform_points,
    wxyz_position_from_se3,
)

SCHEMA = "atconsole.workspace_calibration"
VERSION = 1
MIN_SPREAD = 0.01  # m, RMS spread of the points across their best-fit line


class WorkspaceError(MappingError, ValueError):
    """A calibration, its file, or a pose given to the workspace map is unusable."""


@dataclass(frozen=True, eq=False)
class WorkspaceCalibration:
    """p_base = scale * rotation @ p_camera + translation.

    rotation: (3, 3) float64 base_R_camera; translation: (3,) m; scale > 0 (1 for a rigid
    fit). residuals: (N,) m per calibration pair (empty if unknown); rms: their RMS (m).
    """

    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    scale: float = 1.0
    residuals: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))
    description: str = ""

    def __post_init__(self) -> None:
        rotation = np.array(self.rotation, dtype=np.float64)
        translation = np.array(self.translation, dtype=np.float64).reshape(-1)
        if rotation.shape != (3, 3) or not np.all(np.isfinite(rotation)):
            raise WorkspaceError("calibration rotation must be a finite 3x3 matrix")
        if np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-6 or np.linalg.det(rotation) < 0:
            raise WorkspaceError("calibration rotation is not orthonormal and right-handed")
        if translation.shape != (3,) or not np.all(np.isfinite(translation)):
            raise WorkspaceError("calibration translation must be 3 finite numbers (m)")
        if not (math.isfinite(self.scale) and self.scale > 0.0):
            raise WorkspaceError(f"calibration scale {self.scale!r} invalid (accepted: > 0)")
        residuals = np.array(self.residuals, dtype=np.float64).reshape(-1)
        for name, value in (("rotation", rotation), ("translation", translation)):
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        residuals.flags.writeable = False
        object.__setattr__(self, "residuals", residuals)
        object.__setattr__(self, "scale", float(self.scale))

    @property
    def rms(self) -> float:
        """RMS residual (m) of the calibration pairs (0 if none are stored)."""
        return float(np.sqrt(np.mean(self.residuals**2))) if self.residuals.size else 0.0

    @property
    def base_T_camera(self) -> Matrix4:
        """The rigid part (4x4): the camera frame in the base frame, scale left out."""
        return se3(self.rotation, self.translation)

    def map_points(self, points_camera: ArrayLike) -> NDArray[np.float64]:
        """Points (N, 3) m in the camera frame -> (N, 3) m in the base frame."""
        return self.scale * transform_points(se3(self.rotation), points_camera) + self.translation


def calibrate(
    camera_points: ArrayLike,
    base_points: ArrayLike,
    with_scale: bool = False,
    min_spread: float = MIN_SPREAD,
    description: str = "",
) -> WorkspaceCalibration:
    """Least-squares camera -> base fit (Umeyama) from paired positions (N, 3) m, N >= 3.

    Raises WorkspaceError for mismatched, non-finite, too few or collinear pairs.
    """
    fit = fit_points(
        camera_points,
        base_points,
        with_scale=with_scale,
        min_spread=min_spread,
        names=("camera_points", "base_points"),
        hint="hold poses that span a plane",
        error=WorkspaceError,
    )
    return WorkspaceCalibration(
        fit.rotation, fit.translation, fit.scale, fit.residuals, description
    )


# Embedded sim cell: a camera on the operator's desk looks at the operator, who faces it. Hand
# motion towards the camera (-z) moves the palm forward (+x), to the operator's left (+x in
# the image) to the robot's left (+y), up (-y) up (+z); a hand 0.6 m in front of the lens
# maps to the palm at the cell's home pose (assets/cell/default_cell.yaml), (0.255, -0.340,
# 0.221) m in the arm base (torso) frame.
DEFAULT_CALIBRATION = WorkspaceCalibration(
    rotation=np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]),
    translation=np.array([0.855, -0.340, 0.221]),
    description="default for the embedded sim cell: camera facing the operator",
)


def save_calibration(calibration: WorkspaceCalibration, path: Path) -> None:
    """Write `calibration` as JSON (schema atconsole.workspace_calibration, version 1)."""
    wxyz, position = wxyz_position_from_se3(calibration.base_T_camera)
    data = {
        "schema": SCHEMA,
        "version": VERSION,
        "description": calibration.description,
        "base_T_camera": {"wxyz": wxyz.tolist(), "position": position.tolist()},
        "scale": calibration.scale,
        "residuals": calibration.residuals.tolist(),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(data, indent=2) + "\n")


def _numbers(value: Any, count: int | None, where: str) -> list[float]:
    if not isinstance(value, list) or (count is not None and len(value) != count):
        size = f"{count} numbers" if count is not None else "a list of numbers"
        raise WorkspaceError(f"{where} must be {size}, got {value!r}")
    for k, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise WorkspaceError(f"{where}[{k}] must be a finite number, got {v!r}")
    return [float(v) for v in value]


def load_calibration(path: Path) -> WorkspaceCalibration:
    """Read and validate a calibration file; WorkspaceError names the offending field."""
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, json.JSONDecodeError) as e:
        raise WorkspaceError(f"{path}: cannot read a JSON calibration ({e})") from e
    if not isinstance(data, dict):
        raise WorkspaceError(f"{path}: top level must be an object")
    if data.get("schema") != SCHEMA:
        raise WorkspaceError(f"{path}: schema must be {SCHEMA!r}, got {data.get('schema')!r}")
    if data.get("version") != VERSION:
        raise WorkspaceError(f"{path}: version {data.get('version')!r} unsupported (1)")
    allowed = {"schema", "version", "description", "base_T_camera", "scale", "residuals"}
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise WorkspaceError(f"{path}: unknown fields {unknown} (accepted: {sorted(allowed)})")
    pose = data.get("base_T_camera")
    if not isinstance(pose, dict) or set(pose) != {"wxyz", "position"}:
        raise WorkspaceError(f"{path}: base_T_camera must be an object with wxyz, position")
    wxyz = np.array(_numbers(pose["wxyz"], 4, f"{path}: base_T_camera.wxyz"))
    norm = float(np.linalg.norm(wxyz))
    if abs(norm - 1.0) > 1e-6:
        raise WorkspaceError(f"{path}: base_T_camera.wxyz must be a unit quaternion (|q| {norm})")
    position = _numbers(pose["position"], 3, f"{path}: base_T_camera.position")
    scale = data.get("scale", 1.0)
    if isinstance(scale, bool) or not isinstance(scale, int | float):
        raise WorkspaceError(f"{path}: scale must be a number > 0, got {scale!r}")
    if not (math.isfinite(scale) and scale > 0):
        raise WorkspaceError(f"{path}: scale must be a number > 0, got {scale!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise WorkspaceError(f"{path}: description must be a string")
    residuals = _numbers(data.get("residuals", []), None, f"{path}: residuals")
    base_T_camera = se3_from_wxyz_position(wxyz / norm, position)
    return WorkspaceCalibration(
        base_T_camera[:3, :3], base_T_camera[:3, 3], float(scale), np.array(residuals), description
    )


def _pose(value: ArrayLike, what: str) -> Matrix4:
    try:
        matrix = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise WorkspaceError(f"{what} must be a 4x4 numeric matrix") from e
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise WorkspaceError(f"{what} must be a finite 4x4 matrix, got shape {matrix.shape}")
    rotation = matrix[:3, :3]
    if np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-6 or np.linalg.det(rotation) < 0:
        raise WorkspaceError(f"{what} rotation is not orthonormal and right-handed")
    return matrix


@dataclass(frozen=True, eq=False)
class WorkspaceMapConfig:
    """Settings of the wrist -> palm map.

    `wrist_R_palm`: (w, x, y, z) rotation of the robot palm frame in the tracked wrist frame
    (identity: for a right hand the wrist frame of mapping/wrist_pose.py has the palm's axes).
    `motion_scale` > 0: robot displacement per human displacement (m/m) about the anchor.
    `orientation`: "relative" or "absolute" (see the module docstring).
    """

    calibration: WorkspaceCalibration = DEFAULT_CALIBRATION
    wrist_R_palm: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    motion_scale: float = 1.0
    orientation: Literal["relative", "absolute"] = "relative"

    def __post_init__(self) -> None:
        wxyz = np.asarray(self.wrist_R_palm, dtype=np.float64)
        if wxyz.shape != (4,) or not np.all(np.isfinite(wxyz)):
            raise WorkspaceError(f"wrist_R_palm must be 4 finite numbers (w, x, y, z): {wxyz}")
        if abs(float(np.linalg.norm(wxyz)) - 1.0) > 1e-6:
            raise WorkspaceError("wrist_R_palm must be a unit quaternion")
        scale = self.motion_scale
        if not (isinstance(scale, int | float) and math.isfinite(scale) and scale > 0):
            raise WorkspaceError(f"motion_scale {scale!r} invalid (accepted: a number > 0)")
        if self.orientation not in ("relative", "absolute"):
            raise WorkspaceError(
                f"orientation {self.orientation!r} invalid (accepted: relative, absolute)"
            )


class WorkspaceMap:
    """camera_T_wrist -> base_T_palm target with a clutch (one caller, e.g. the teleop loop)."""

    def __init__(self, config: WorkspaceMapConfig | None = None) -> None:
        self.config = config or WorkspaceMapConfig()
        calibration = self.config.calibration
        self._rotation = np.array(calibration.rotation)
        self._gain = self.config.motion_scale * calibration.scale
        self._wrist_R_palm = se3_from_wxyz_position(self.config.wrist_R_palm, [0, 0, 0])[:3, :3]
        self._anchor: tuple[NDArray[np.float64], NDArray[np.float64], Matrix4] | None = None

    @property
    def is_engaged(self) -> bool:
        """True between engage() and disengage()."""
        return self._anchor is not None

    def base_T_human_palm(self, camera_T_wrist: ArrayLike) -> Matrix4:
        """The tracked hand as a palm pose in the base frame (calibration and offset, no clutch)."""
        pose = _pose(camera_T_wrist, "camera_T_wrist")
        rotation = self._rotation @ pose[:3, :3] @ self._wrist_R_palm
        return se3(rotation, self.config.calibration.map_points(pose[:3, 3])[0])

    def engage(self, camera_T_wrist: ArrayLike, base_T_palm_now: ArrayLike) -> None:
        """Anchor the human pose to the robot's current palm pose (re-anchors if engaged)."""
        human = _pose(camera_T_wrist, "camera_T_wrist")
        robot = _pose(base_T_palm_now, "base_T_palm_now").copy()
        self._anchor = (human[:3, :3].copy(), human[:3, 3].copy(), robot)

    def disengage(self) -> None:
        """Release the clutch: target() returns None until the next engage()."""
        self._anchor = None

    def target(self, camera_T_wrist: ArrayLike) -> Matrix4 | None:
        """base_T_palm target (4x4) for the tracked wrist, or None while disengaged."""
        if self._anchor is None:
            return None
        pose = _pose(camera_T_wrist, "camera_T_wrist")
        wrist_rotation_0, wrist_position_0, robot = self._anchor
        out = np.eye(4)
        out[:3, 3] = robot[:3, 3] + self._gain * (self._rotation @ (pose[:3, 3] - wrist_position_0))
        if self.config.orientation == "absolute":
            out[:3, :3] = self._rotation @ pose[:3, :3] @ self._wrist_R_palm
        else:
            delta = self._rotation @ pose[:3, :3] @ wrist_rotation_0.T @ self._rotation.T
            out[:3, :3] = delta @ robot[:3, :3]
        return out


__all__ = [
    "DEFAULT_CALIBRATION",
    "SCHEMA",
    "VERSION",
    "WorkspaceCalibration",
    "WorkspaceError",
    "WorkspaceMap",
    "WorkspaceMapConfig",
    "calibrate",
    "load_calibration",
    "save_calibration",
]
