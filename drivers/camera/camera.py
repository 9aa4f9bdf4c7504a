"""Abstract camera driver and the captured frame it delivers."""

from __future__ import annotations

import abc
import importlib
import time
from dataclasses import dataclass
from types import ModuleType, TracebackType

import numpy as np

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
    """

    image: np.ndarray
    frame_index: int
    stamp: float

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


class CameraDriver(abc.ABC):
    """A source of CameraFrames that keeps only the latest one."""

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the source and start capturing; DriverError if it cannot be opened."""

    @abc.abstractmethod
    def disconnect(self) -> None:
        """Stop capturing and release the source. Safe to call twice."""

    @property
    @abc.abstractmethod
    def is_connected(self) -> bool:
        """True between a successful `connect()` and `disconnect()`."""

    @abc.abstractmethod
    def latest_frame(self) -> CameraFrame | None:
        """The newest frame, or None if none was captured yet."""

    def wait_for_frame(self, timeout: float = 1.0, newer_than: int | None = None) -> CameraFrame:
        """Wait for a frame (with frame_index > `newer_than`); DriverError after `timeout` s."""
        deadline = time.monotonic() + timeout
        while True:
            frame = self.latest_frame()
            if frame is not None and (newer_than is None or frame.frame_index > newer_than):
                return frame
            if time.monotonic() >= deadline:
                raise DriverError(f"no camera frame within {timeout:.3f} s")
            time.sleep(0.002)

    def __enter__(self) -> CameraDriver:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.disconnect()
