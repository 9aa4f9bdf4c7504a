"""Pinhole camera intrinsics: a versioned JSON file with field-named errors, and a rough default.

Format (schema "atconsole.camera_intrinsics", version 1)::

    {
      "schema": "atconsole.camera_intrinsics",
      "version": 1,
      "image_size": [640, 480],
      "camera_matrix": [[fx, 0, cx], [0, fy, cy], [0, 0, 1]],
      "dist_coeffs": [k1, k2, p1, p2, k3],
      "rms_px": 0.31,
      "views": 18,
      "description": "free text (optional)"
    }

`camera_matrix` and `dist_coeffs` are OpenCV's (pixels; 4, 5, 8, 12 or 14 coefficients).
`rms_px` is the calibration's RMS reprojection error and `views` the number of board views it
used; both are null for an estimate that was not calibrated.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.errors import IntrinsicsError

SCHEMA = "atconsole.camera_intrinsics"
VERSION = 1
DIST_LENGTHS: tuple[int, ...] = (4, 5, 8, 12, 14)
DEFAULT_HORIZONTAL_FOV_DEG = 60.0
"""Assumed horizontal field of view of an uncalibrated camera (a typical webcam: 55-78 deg)."""

_REQUIRED = {"schema", "version", "image_size", "camera_matrix", "dist_coeffs"}
_OPTIONAL = {"rms_px", "views", "description"}


@dataclass(frozen=True, eq=False)
class CameraIntrinsics:
    """camera_matrix: (3, 3) float64 K in px; dist_coeffs: (N,) float64 OpenCV distortion;
    image_size: (width, height) px the calibration holds for; rms_px, views: of the calibration
    (None when estimated)."""

    camera_matrix: NDArray[np.float64]
    dist_coeffs: NDArray[np.float64]
    image_size: tuple[int, int]
    rms_px: float | None = None
    views: int | None = None
    description: str = field(default="")

    def __post_init__(self) -> None:
        object.__setattr__(self, "camera_matrix", _camera_matrix(self.camera_matrix))
        object.__setattr__(self, "dist_coeffs", _dist_coeffs(self.dist_coeffs))
        object.__setattr__(self, "image_size", _image_size(self.image_size))
        if self.rms_px is not None and not (_is_number(self.rms_px) and self.rms_px >= 0):
            raise IntrinsicsError(f"rms_px must be null or a number >= 0, got {self.rms_px!r}")
        if self.views is not None and not (_is_int(self.views) and self.views > 0):
            raise IntrinsicsError(f"views must be null or an integer > 0, got {self.views!r}")
        if not isinstance(self.description, str):
            raise IntrinsicsError(f"description must be a string, got {self.description!r}")

    @property
    def calibrated(self) -> bool:
        return self.rms_px is not None

    @property
    def fx(self) -> float:
        return float(self.camera_matrix[0, 0])

    @property
    def fy(self) -> float:
        return float(self.camera_matrix[1, 1])

    @property
    def cx(self) -> float:
        return float(self.camera_matrix[0, 2])

    @property
    def cy(self) -> float:
        return float(self.camera_matrix[1, 2])

    def check_image_size(self, size: tuple[int, int]) -> None:
        """Raise IntrinsicsError unless frames of `size` (width, height) match the calibration."""
        if tuple(size) != self.image_size:
            raise IntrinsicsError(
                f"frames are {size[0]}x{size[1]} px but the intrinsics hold for "
                f"{self.image_size[0]}x{self.image_size[1]}: calibrate at this resolution"
            )


def estimate_intrinsics(
    width: int, height: int, horizontal_fov_deg: float = DEFAULT_HORIZONTAL_FOV_DEG
) -> CameraIntrinsics:
    """An uncalibrated guess: square pixels, principal point at the centre, no distortion, and
    fx = fy from an assumed horizontal field of view (deg).

    Only an approximation: the depth of a tracked hand scales with the focal length, so a wrong
    field of view makes every distance wrong by the same factor. Calibrate for control.
    """
    if not 1.0 <= horizontal_fov_deg <= 170.0:
        raise IntrinsicsError(f"horizontal_fov_deg must be in [1, 170], got {horizontal_fov_deg}")
    size = _image_size((width, height))
    focal = 0.5 * size[0] / math.tan(math.radians(horizontal_fov_deg) / 2.0)
    k = np.array([[focal, 0.0, size[0] / 2.0], [0.0, focal, size[1] / 2.0], [0.0, 0.0, 1.0]])
    return CameraIntrinsics(
        k, np.zeros(5), size, description=f"estimated: {horizontal_fov_deg:g} deg horizontal FOV"
    )


def to_dict(intrinsics: CameraIntrinsics) -> dict[str, Any]:
    """The JSON document of `intrinsics`."""
    return {
        "schema": SCHEMA,
        "version": VERSION,
        "image_size": list(intrinsics.image_size),
        "camera_matrix": intrinsics.camera_matrix.tolist(),
        "dist_coeffs": intrinsics.dist_coeffs.tolist(),
        "rms_px": intrinsics.rms_px,
        "views": intrinsics.views,
        "description": intrinsics.description,
    }


def from_dict(document: Any) -> CameraIntrinsics:
    """Validate a parsed document; IntrinsicsError names the offending field."""
    if not isinstance(document, dict):
        raise IntrinsicsError(f"intrinsics must be a JSON object, got {type(document).__name__}")
    unknown = set(document) - _REQUIRED - _OPTIONAL
    if unknown:
        raise IntrinsicsError(
            f"unknown field(s) {sorted(unknown)}; accepted: {sorted(_REQUIRED | _OPTIONAL)}"
        )
    missing = _REQUIRED - set(document)
    if missing:
        raise IntrinsicsError(f"missing field(s) {sorted(missing)}")
    if document["schema"] != SCHEMA:
        raise IntrinsicsError(f"schema must be {SCHEMA!r}, got {document['schema']!r}")
    if document["version"] != VERSION or not _is_int(document["version"]):
        raise IntrinsicsError(f"version must be {VERSION}, got {document['version']!r}")
    return CameraIntrinsics(
        camera_matrix=document["camera_matrix"],
        dist_coeffs=document["dist_coeffs"],
        image_size=document["image_size"],
        rms_px=document.get("rms_px"),
        views=document.get("views"),
        description=document.get("description", ""),
    )


def load(path: str | Path) -> CameraIntrinsics:
    """Read and validate an intrinsics file."""
    path = Path(path)
    try:
        document = json.loads(path.read_text())
    except OSError as e:
        raise IntrinsicsError(f"cannot read intrinsics file {path}: {e}") from e
    except json.JSONDecodeError as e:
        raise IntrinsicsError(f"{path} is not JSON: {e}") from e
    try:
        return from_dict(document)
    except IntrinsicsError as e:
        raise IntrinsicsError(f"{path}: {e}") from e


def dump(intrinsics: CameraIntrinsics, path: str | Path) -> Path:
    """Write `intrinsics` as JSON to `path` (parent folders created)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_dict(intrinsics), indent=2) + "\n")
    return path


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value: Any) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _numbers(value: ArrayLike, name: str) -> NDArray[np.float64]:
    try:
        raw = np.asarray(value)
    except (TypeError, ValueError) as e:
        raise IntrinsicsError(f"{name} must be an array of numbers, got {value!r}") from e
    if raw.dtype.kind not in "iuf":
        raise IntrinsicsError(f"{name} must be an array of numbers, got {value!r}")
    array = raw.astype(np.float64)
    if not np.all(np.isfinite(array)):
        raise IntrinsicsError(f"{name} must hold finite numbers, got {value!r}")
    return array


def _camera_matrix(value: ArrayLike) -> NDArray[np.float64]:
    k = _numbers(value, "camera_matrix")
    if k.shape != (3, 3):
        raise IntrinsicsError(f"camera_matrix must be 3x3, got shape {k.shape}")
    if not (k[0, 0] > 0 and k[1, 1] > 0):
        raise IntrinsicsError(f"camera_matrix: fx and fy must be > 0, got {k[0, 0]}, {k[1, 1]}")
    if k[1, 0] != 0 or not np.array_equal(k[2], [0.0, 0.0, 1.0]):
        raise IntrinsicsError(
            "camera_matrix must have the form [[fx, s, cx], [0, fy, cy], [0, 0, 1]]"
        )
    k.setflags(write=False)
    return k


def _dist_coeffs(value: ArrayLike) -> NDArray[np.float64]:
    dist = _numbers(value, "dist_coeffs").reshape(-1)
    if dist.size not in DIST_LENGTHS:
        raise IntrinsicsError(f"dist_coeffs must have {DIST_LENGTHS} entries, got {dist.size}")
    dist.setflags(write=False)
    return dist


def _image_size(value: Any) -> tuple[int, int]:
    if (
        not isinstance(value, list | tuple)
        or len(value) != 2
        or not all(_is_int(v) and v > 0 for v in value)
    ):
        raise IntrinsicsError(
            f"image_size must be [width, height], positive integers, got {value!r}"
        )
    return int(value[0]), int(value[1])


__all__ = [
    "DEFAULT_HORIZONTAL_FOV_DEG",
    "SCHEMA",
    "VERSION",
    "CameraIntrinsics",
    "dump",
    "estimate_intrinsics",
    "from_dict",
    "load",
    "to_dict",
]
