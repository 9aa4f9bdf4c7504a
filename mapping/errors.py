"""The mapping package's errors: the root MappingError, and the camera-based wrist tracking's
(landmarker, PnP, filter, intrinsics, camera calibration). The lookup tables, kinematics,
workspace and registration errors subclass MappingError where they are raised."""

from __future__ import annotations


class MappingError(Exception):
    """The root of the mapping package's errors."""


class TrackingError(MappingError):
    """Base error of the wrist tracking pipeline."""


class ModelBundleError(TrackingError, FileNotFoundError):
    """The HandLandmarker model bundle is missing or cannot be built."""


class IntrinsicsError(TrackingError, ValueError):
    """A camera intrinsics file or value is malformed; the message names the field."""


class CameraCalibrationError(TrackingError, ValueError):
    """A checkerboard calibration cannot be done (too few usable views, bad board spec)."""


class FilterInputError(TrackingError, ValueError):
    """A filter sample is non-finite, has the wrong shape, or its time does not increase."""


__all__ = [
    "CameraCalibrationError",
    "FilterInputError",
    "IntrinsicsError",
    "MappingError",
    "ModelBundleError",
    "TrackingError",
]
