"""Synthetic camera videos: a real hand photo moved along a known image-plane path.

Each frame is the photo, scaled by `base_scale`, under a similarity (rotation about the image
centre, scale, translation) on a canvas of the photo's background colour. The path is known,
so tests and benchmarks can check what the wrist tracker recovers and feed the camera replay
driver with a moving hand.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from drivers.camera.camera import load_cv2


@dataclass(frozen=True)
class ImageMotion:
    """One frame's similarity: rotation (deg, counter-clockwise as displayed), scale, shift (px)."""

    angle_deg: float = 0.0
    scale: float = 1.0
    dx_px: float = 0.0
    dy_px: float = 0.0


def circle_path(
    frames: int,
    radius_px: float = 40.0,
    angle_deg: float = 10.0,
    scale: float = 0.1,
    settle: int = 8,
) -> list[ImageMotion]:
    """`settle` still frames, then one slow loop: a circle of `radius_px`, a rotation swing of
    +-`angle_deg` and a scale swing of +-`scale`, back to the start at the last frame."""
    still = [ImageMotion()] * settle
    moving = []
    for i in range(frames - settle):
        phase = 2.0 * math.pi * (i + 1) / max(1, frames - settle)
        moving.append(
            ImageMotion(
                angle_deg=angle_deg * math.sin(phase),
                scale=1.0 + scale * math.sin(phase / 2.0) ** 2,
                dx_px=radius_px * (math.cos(phase) - 1.0),
                dy_px=radius_px * math.sin(phase),
            )
        )
    return still + moving


def render(image: np.ndarray, motion: ImageMotion, base_scale: float = 0.6) -> np.ndarray:
    """The frame of `image` (H, W, 3 BGR) under `motion`, same size as `image`."""
    cv2 = load_cv2()
    height, width = image.shape[:2]
    corner = image[: height // 8, -width // 6 :].reshape(-1, 3)
    background = tuple(float(v) for v in np.median(corner, axis=0))
    centre = (width / 2, height / 2)
    m = cv2.getRotationMatrix2D(centre, motion.angle_deg, base_scale * motion.scale)
    m[:, 2] += (motion.dx_px, motion.dy_px)
    return np.asarray(cv2.warpAffine(image, m, (width, height), borderValue=background))


def write_video(
    path: str | Path, image: np.ndarray, path_motion: list[ImageMotion], fps: float = 30.0
) -> Path:
    """Write the frames of `path_motion` as an MJPG AVI at `fps`; returns the path."""
    cv2 = load_cv2()
    out = Path(path)
    height, width = image.shape[:2]
    writer = cv2.VideoWriter(str(out), cv2.VideoWriter_fourcc(*"MJPG"), fps, (width, height))
    if not writer.isOpened():
        raise OSError(f"cannot write video {out}")
    try:
        for motion in path_motion:
            writer.write(render(image, motion))
    finally:
        writer.release()
    return out
