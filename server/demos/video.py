"""The camera stream of an export as one H.264 mp4 (PyAV): every tick of every episode a frame."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from server.demos.errors import DemoError

CODEC = "h264"
PIX_FMT = "yuv420p"


@dataclass(frozen=True)
class VideoInfo:
    """What LeRobot's info.json says about a video feature."""

    width: int
    height: int
    fps: int
    frames: int

    def as_feature_info(self) -> dict[str, object]:
        return {
            "video.height": self.height,
            "video.width": self.width,
            "video.codec": CODEC,
            "video.pix_fmt": PIX_FMT,
            "video.is_depth_map": False,
            "video.fps": self.fps,
            "video.channels": 3,
            "has_audio": False,
        }


def encode_video(
    path: Path, frames: Iterable[NDArray[np.uint8]], size: tuple[int, int], fps: int
) -> VideoInfo:
    """Write RGB frames (H, W, 3) uint8 of `size` (width, height), even, at `fps` as mp4.

    Each frame is shown for one tick (pts = its index); a keyframe every 2 frames keeps
    random access cheap, as LeRobot's own encoder does."""
    import av

    width, height = size
    if width % 2 or height % 2:
        raise DemoError(f"video size must be even for {PIX_FMT}, got {width}x{height}")
    path.parent.mkdir(parents=True, exist_ok=True)
    count = 0
    with av.open(str(path), "w") as container:
        stream = container.add_stream("libx264", rate=fps)
        stream.width, stream.height, stream.pix_fmt = width, height, PIX_FMT
        stream.time_base = Fraction(1, fps)
        stream.codec_context.gop_size = 2
        stream.options = {"crf": "23", "preset": "veryfast"}
        for image in frames:
            frame = av.VideoFrame.from_ndarray(np.ascontiguousarray(image), format="rgb24")
            frame.pts = count
            for packet in stream.encode(frame):
                container.mux(packet)
            count += 1
        for packet in stream.encode(None):
            container.mux(packet)
    return VideoInfo(width, height, fps, count)


def count_frames(path: Path) -> int:
    """Decode the mp4 and count its frames."""
    import av

    with av.open(str(path)) as container:
        return sum(1 for _ in container.decode(video=0))
