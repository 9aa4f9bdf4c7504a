"""Errors of the camera-based wrist tracking (landmarker, PnP, filter, intrinsics, calibration)."""

from __future__ import annotations


class TrackingError(Exception):
    """Base error of the wrist tracking pipeline."""


class ModelBundleError(TrackingError, FileNotFoundError):
    """The HandLandmarker model bundle is missing or cannot be built."""


class IntrinsicsError(TrackingError, ValueError):
    """A camera intrinsics file or value is malformed; the message names the field."""


class CalibrationError(TrackingError, ValueError):
    """A checkerboard calibration cannot be done (too few usable views, bad board spec)."""


class FilterInputError(TrackingError, ValueError):
    """A filter sample is non-finite, has the wrong shape, or its time does not increase."""


__all__ = [
    "CalibrationError",
    "FilterInputError",
    "IntrinsicsError",
    "ModelBundleError",
    "TrackingError",
]
