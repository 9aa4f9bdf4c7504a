"""Abstract camera driver and the captured frame it delivers."""

from __future__ import annotations

import importlib
import time
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from drivers.device import FrameSource
from drivers.errors import DriverError


def load_cv2() -> ModuleType:
    """Import OpenCV on first use, so the camera package imports without it."""
    try:
        return importlib.import_module("cv2")
    except ImportError as e:
        raise DriverError(
            "camera drivers need OpenCV: pip install opencv-python-headless "
            "(never together with opencv-python or opencv-contrib-python)"
        ) from e


@dataclass(frozen=True, eq=False)
class CameraFrame:
    """One captured image.

    image: (H, W, 3) uint8, BGR channel order (OpenCV's), read-only.
    frame_index: the driver's capture counter (keeps counting across reconnects and loops).
    stamp: time.monotonic() (s) when the frame was captured (or, for replays, due).
    grab_s: s from `stamp` until the driver handed the frame out (decoding the camera's buffer,
        converting it to BGR): the first stage of the frame's latency.
    """

    image: np.ndarray
    frame_index: int
    stamp: float
    grab_s: float = 0.0

    def __post_init__(self) -> None:
        image = self.image
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ValueError(
                f"CameraFrame.image must be (H, W, 3) uint8 BGR, got {image.shape} {image.dtype}"
            )
        if image.flags.writeable:
            image = image.copy() if not image.flags.owndata else image
            image.setflags(write=False)
            object.__setattr__(self, "image", image)

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) in pixels."""
        return int(self.image.shape[1]), int(self.image.shape[0])

    def age(self, now: float | None = None) -> float:
        """Seconds since `stamp` (monotonic clock)."""
        return (time.monotonic() if now is None else now) - self.stamp


class CameraDriver(FrameSource[CameraFrame]):
    """A source of CameraFrames that keeps only the latest one."""

    kind = "camera"
