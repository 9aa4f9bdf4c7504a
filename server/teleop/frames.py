"""Camera frames for recording: downsampled and JPEG-encoded where they are captured."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True)
class FrameSampling:
    """Keep every `every`-th camera frame, `width` px wide (aspect kept), at JPEG `quality`."""

    every: int = 3
    width: int = 160
    quality: int = 80


class FrameTap:
    """Called with every camera frame (drivers.camera CameraFrame); passes every n-th on as
    `send(stamp, camera_index, jpeg)`, on the caller's (camera) thread."""

    def __init__(self, sampling: FrameSampling, send: Callable[[float, int, bytes], None]) -> None:
        self.sampling, self._send = sampling, send
        self._seen = 0

    def __call__(self, frame: Any) -> None:
        self._seen += 1
        if (self._seen - 1) % self.sampling.every == 0:
            jpeg = encode_frame(frame.image, self.sampling.width, self.sampling.quality)
            self._send(frame.stamp, frame.frame_index, jpeg)


def encode_frame(image: NDArray[np.uint8], width: int, quality: int = 80) -> bytes:
    """A BGR image (H, W, 3) uint8 resized to `width` px (even sizes, for video) as JPEG."""
    import cv2

    height = max(2, int(round(image.shape[0] * width / image.shape[1])) // 2 * 2)
    width = max(2, width // 2 * 2)
    small = cv2.resize(image, (width, height), interpolation=cv2.INTER_AREA)
    ok, data = cv2.imencode(".jpg", small, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ValueError("JPEG encoding of a camera frame failed")
    return data.tobytes()


def decode_frame(jpeg: bytes) -> NDArray[np.uint8]:
    """JPEG bytes -> RGB image (H, W, 3) uint8."""
    import cv2

    image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
    if image is None:
        raise ValueError("not a decodable JPEG frame")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
