"""Live camera through cv2.VideoCapture: capture thread, latest frame, drop counts, reconnects."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from drivers.camera.camera import CameraDriver, CameraFrame, load_cv2
from drivers.errors import DriverConfigError, DriverError
from drivers.registry import register, reject_unknown_keys
from drivers.worker_thread import WorkerThread

if TYPE_CHECKING:
    from cv2 import VideoCapture

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class OpenCVCameraConfig:
    """A cv2.VideoCapture source: device index (int), file path or stream URL (str).

    `width`/`height` (px) and `fps` are requested from the device when given. After a failed
    read the source is reopened, waiting `backoff_initial_s` then doubling up to `backoff_max_s`.
    """

    source: int | str = 0
    width: int | None = None
    height: int | None = None
    fps: float | None = None
    reconnect: bool = True
    backoff_initial_s: float = 0.1
    backoff_max_s: float = 2.0

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> OpenCVCameraConfig:
        """Validate a registry config mapping (without its `type` key)."""
        reject_unknown_keys(cls, config, "opencv camera")
        cfg = cls(**config)
        if isinstance(cfg.source, bool) or not isinstance(cfg.source, int | str):
            raise DriverConfigError(f"camera source must be an int or a str, got {cfg.source!r}")
        if not 0 < cfg.backoff_initial_s <= cfg.backoff_max_s:
            raise DriverConfigError("need 0 < backoff_initial_s <= backoff_max_s")
        return cfg


@dataclass(frozen=True)
class CameraStats:
    """Counters: frames captured, captured but replaced before anyone read them, failed reads,
    successful reopens and failed reopen attempts."""

    captured: int
    overwritten: int
    read_failures: int
    reconnects: int
    failed_reopens: int


class OpenCVCamera(CameraDriver):
    """Captures continuously on a thread and keeps the newest frame only."""

    poll_interval = None  # frames are notified as they arrive

    def __init__(self, config: OpenCVCameraConfig | None = None) -> None:
        self.config = config or OpenCVCameraConfig()
        self._cap: VideoCapture | None = None
        self._worker = WorkerThread("opencv-camera")
        self._lock = threading.Lock()
        self._latest: CameraFrame | None = None
        self._fetched = True
        self._index = -1
        self._counts = dict.fromkeys(
            ("captured", "overwritten", "read_failures", "reconnects", "failed_reopens"), 0
        )

    @property
    def is_connected(self) -> bool:
        return self._worker.started

    @property
    def stats(self) -> CameraStats:
        """A snapshot of the counters."""
        with self._lock:
            return CameraStats(**self._counts)

    def connect(self) -> None:
        if self._worker.started:
            return
        self._cap = self._open()
        if self._cap is None:
            raise DriverError(
                f"cannot open camera source {self.config.source!r} "
                "(device index, video file path or stream URL): not found, busy or unsupported"
            )
        self._worker.start(self._loop)
        logger.info("camera %r opened", self.config.source)

    def disconnect(self) -> None:
        self._worker.stop()
        if self._cap is not None:
            self._cap.release()
            self._cap = None
            logger.info("camera %r released", self.config.source)

    def latest_frame(self) -> CameraFrame | None:
        with self._lock:
            self._fetched = True
            return self._latest

    def _open(self) -> VideoCapture | None:
        cv2 = load_cv2()
        cap: VideoCapture = cv2.VideoCapture(self.config.source)
        if not cap.isOpened():
            cap.release()
            return None
        for prop, value in (
            (cv2.CAP_PROP_FRAME_WIDTH, self.config.width),
            (cv2.CAP_PROP_FRAME_HEIGHT, self.config.height),
            (cv2.CAP_PROP_FPS, self.config.fps),
        ):
            if value is not None:
                cap.set(prop, float(value))
        return cap

    def _publish(self, image: np.ndarray, stamp: float) -> None:
        """`stamp`: when the frame arrived (grab() returned); its decoding and conversion since
        then are the frame's `grab_s`."""
        cv2 = load_cv2()
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        elif image.shape[2] == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2BGR)
        self._index += 1
        grab_s = time.monotonic() - stamp
        frame = CameraFrame(image=image, frame_index=self._index, stamp=stamp, grab_s=grab_s)
        with self._lock:
            self._counts["captured"] += 1
            if not self._fetched:
                self._counts["overwritten"] += 1
            self._latest = frame
            self._fetched = False
        self._notify_frame()

    def _loop(self) -> None:
        backoff = self.config.backoff_initial_s
        while not self._worker.stopping.is_set():
            cap = self._cap
            ok, image, arrived = False, None, 0.0
            if cap is not None and cap.grab():  # waits for the next frame
                arrived = time.monotonic()
                ok, image = cap.retrieve()  # decodes it
            if ok and image is not None:
                self._publish(image, arrived)
                backoff = self.config.backoff_initial_s
                continue
            if cap is not None:
                with self._lock:
                    self._counts["read_failures"] += 1
                if not self.config.reconnect:
                    logger.warning("camera %r: read failed, capture stopped", self.config.source)
                    return
                logger.warning("camera %r: read failed, reopening", self.config.source)
                cap.release()
                self._cap = None
            if self._worker.stopping.wait(backoff):
                return
            backoff = min(2 * backoff, self.config.backoff_max_s)
            self._cap = self._open()
            with self._lock:
                self._counts["reconnects" if self._cap is not None else "failed_reopens"] += 1
            if self._cap is not None:
                logger.info("camera %r reopened", self.config.source)


@register("camera", "opencv")
def _build_opencv_camera(config: Mapping[str, Any]) -> OpenCVCamera:
    return OpenCVCamera(OpenCVCameraConfig.from_mapping(config))
