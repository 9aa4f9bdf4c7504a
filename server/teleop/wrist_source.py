"""Where the arm channel's wrist observations come from: camera frames -> WristTracker.

* `InProcessWristSource`: the camera driver and the tracker run on the caller's thread.
* `server.teleop.tracking_process.TrackingProcess`: the same in a child process.

Each observation's `timings` gains "camera_pickup": frame handed out by the camera driver ->
tracker started (s).
"""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Callable
from typing import Any, Protocol

from drivers.camera.camera import CameraDriver
from drivers.errors import DriverError
from server.teleop.frames import FrameTap


class Tracker(Protocol):
    rejections: Counter[str]

    def process(self, frame: Any) -> Any: ...


class WristSource(Protocol):
    rejections: Counter[str]

    def start(self) -> None: ...
    def stop(self) -> None: ...
    def next_observation(self, timeout: float) -> Any | None: ...


class InProcessWristSource:
    """Tracks frames of an (externally connected) camera driver on the calling thread."""

    def __init__(self, camera: CameraDriver, tracker: Tracker, frames: Any = None) -> None:
        """`frames` (server.teleop.frames.FrameSampling): while `on_frame(stamp, camera_index,
        jpeg)` is set (recording), every n-th camera frame goes to it, downsampled."""
        self.camera, self.tracker = camera, tracker
        self.on_frame: Callable[[float, int, bytes], None] | None = None
        self._tap = None
        if frames is not None:
            self._tap = FrameTap(frames, lambda *frame: self._send_frame(*frame))
        self._last_index: int | None = None

    def _send_frame(self, stamp: float, camera_index: int, jpeg: bytes) -> None:
        on_frame = self.on_frame
        if on_frame is not None:
            on_frame(stamp, camera_index, jpeg)

    @property
    def rejections(self) -> Counter[str]:
        return self.tracker.rejections

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def next_observation(self, timeout: float) -> Any | None:
        """The observation of the next new frame; None if none came or it was not tracked."""
        try:
            frame = self.camera.wait_for_frame(timeout, self._last_index)
        except DriverError:
            return None
        self._last_index = frame.frame_index
        picked = time.monotonic()
        if self._tap is not None and self.on_frame is not None:
            self._tap(frame)
        observation = self.tracker.process(frame)
        if observation is not None:
            observation.timings["camera_pickup"] = picked - frame.stamp - frame.grab_s
        return observation
