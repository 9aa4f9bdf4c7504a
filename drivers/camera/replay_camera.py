"""Replay camera: plays a video file at its native frame rate, optionally looping."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivers.camera.camera import CameraDriver, CameraFrame, load_cv2
from drivers.errors import DriverConfigError, DriverError
from drivers.registry import register, reject_unknown_keys
from drivers.worker_thread import WorkerThread

if TYPE_CHECKING:
    import numpy as np
    from cv2 import VideoCapture

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ReplayCameraConfig:
    """Video file `path`, looping, playback `speed` factor, and `fps` (Hz) for files lacking one."""

    path: str
    loop: bool = True
    speed: float = 1.0
    fps: float | None = None

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> ReplayCameraConfig:
        """Validate a registry config mapping (without its `type` key)."""
        reject_unknown_keys(cls, config, "replay camera")
        if "path" not in config:
            raise DriverConfigError("replay camera config needs 'path' (a video file)")
        cfg = cls(**config)
        if not 0 < cfg.speed <= 100:
            raise DriverConfigError(f"speed must be in (0, 100], got {cfg.speed}")
        return cfg


class ReplayCamera(CameraDriver):
    """Decodes a video on a thread: frame i is due (stamped) at t0 + i / (fps * speed), then
    decoded and published, as a camera's frame is captured, then decoded.

    When decoding falls behind, frames are skipped (counted) to stay on the timeline. Without
    `loop` the last frame stays the latest one and `finished` becomes True.
    """

    poll_interval = None  # frames are notified as they arrive

    def __init__(self, config: ReplayCameraConfig) -> None:
        self.config = config
        self._cap: VideoCapture | None = None
        self._worker = WorkerThread("replay-camera")
        self._latest: CameraFrame | None = None
        self.fps = 0.0
        self.finished = False
        self.skipped = 0
        self.loops = 0

    @property
    def is_connected(self) -> bool:
        return self._worker.started

    def connect(self) -> None:
        if self._worker.started:
            return
        path = Path(self.config.path)
        if not path.is_file():
            raise DriverError(f"replay camera: video file {path} does not exist")
        cv2 = load_cv2()
        cap = cv2.VideoCapture(str(path))
        ok, first = cap.read() if cap.isOpened() else (False, None)
        if not ok:
            cap.release()
            raise DriverError(f"replay camera: cannot decode {path} (not a video OpenCV reads)")
        fps = cap.get(cv2.CAP_PROP_FPS)
        if not (math.isfinite(fps) and fps > 0):
            if self.config.fps is None:
                cap.release()
                raise DriverError(f"replay camera: {path} has no frame rate; set 'fps'")
            fps = self.config.fps
        self.fps = float(fps)
        self._cap = cap
        self.finished = False
        self._worker.start(self._loop, first)
        logger.info("replaying %s at %.2f fps x %.2f", path, self.fps, self.config.speed)

    def disconnect(self) -> None:
        self._worker.stop()
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def latest_frame(self) -> CameraFrame | None:
        return self._latest

    def _next_image(self, cap: VideoCapture) -> np.ndarray | None:
        ok, image = cap.read()
        if ok or not self.config.loop:
            return image if ok else None
        cap.set(load_cv2().CAP_PROP_POS_FRAMES, 0)
        ok, image = cap.read()
        self.loops += 1
        return image if ok else None

    def _loop(self, first: np.ndarray | None) -> None:
        cap = self._cap
        assert cap is not None
        period = 1.0 / (self.fps * self.config.speed)
        t0 = time.monotonic()
        image, index, due, grab_s = first, 0, t0, 0.0  # the first frame was decoded in connect()
        while image is not None:
            self._latest = CameraFrame(image=image, frame_index=index, stamp=due, grab_s=grab_s)
            self._notify_frame()
            index += 1
            if self._worker.stopping.wait(max(0.0, t0 + index * period - time.monotonic())):
                return
            while time.monotonic() > t0 + (index + 1) * period and cap.grab():
                index += 1  # decoding is late: skip frames to stay on the timeline
                self.skipped += 1
            # As a camera: the frame is stamped when it is due (captured) and decoded after.
            due = t0 + index * period
            image = self._next_image(cap)
            grab_s = time.monotonic() - due
        self.finished = True
        logger.info("replay of %s finished", self.config.path)


@register("camera", "replay")
def _build_replay_camera(config: Mapping[str, Any]) -> ReplayCamera:
    return ReplayCamera(ReplayCameraConfig.from_mapping(config))
