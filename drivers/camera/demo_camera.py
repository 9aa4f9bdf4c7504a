"""Demo camera: the shipped hand photo moving on a slow circle, played by the replay driver.

For running the whole teleoperation loop without a camera (`ATCONSOLE_CAMERA_DRIVER=demo`):
the wrist tracker sees a real hand photo moving along a known path
(drivers/camera/synthetic_video.py), so with the clutch engaged the arm traces that path. The
video is rendered once per setting into the temporary directory and reused.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from assets import asset_path
from drivers.camera.camera import load_cv2
from drivers.camera.replay_camera import ReplayCamera, ReplayCameraConfig
from drivers.camera.synthetic_video import circle_path, write_video
from drivers.errors import DriverConfigError
from drivers.registry import register, reject_unknown_keys


@dataclass(frozen=True)
class DemoCameraConfig:
    """One loop of `period_s` s at `fps`: a circle of `radius_px` px, +-`angle_deg` rotation."""

    radius_px: float = 40.0
    angle_deg: float = 8.0
    period_s: float = 10.0
    fps: float = 30.0

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> DemoCameraConfig:
        reject_unknown_keys(cls, config, "demo camera")
        cfg = cls(**config)
        values = asdict(cfg)
        if not all(isinstance(v, int | float) and math.isfinite(v) for v in values.values()):
            raise DriverConfigError(f"demo camera settings must be finite numbers: {values}")
        if not (0 <= cfg.radius_px <= 200 and 1 <= cfg.period_s <= 120 and 1 <= cfg.fps <= 120):
            raise DriverConfigError(
                "demo camera: radius_px in [0, 200], period_s in [1, 120] s, fps in [1, 120]"
            )
        return cfg


def demo_video(config: DemoCameraConfig) -> Path:
    """The rendered video for `config` (made on first use)."""
    key = hashlib.sha1(repr(sorted(asdict(config).items())).encode()).hexdigest()[:12]
    path = Path(tempfile.gettempdir()) / f"atconsole-demo-camera-{key}.avi"
    if not path.exists():
        photo = load_cv2().imread(str(asset_path("camera", "hand_photo.jpg")))
        frames = max(2, round(config.period_s * config.fps))
        motion = circle_path(frames, config.radius_px, config.angle_deg)
        partial = path.with_name(path.stem + ".partial.avi")
        write_video(partial, photo, motion, config.fps)
        partial.replace(path)
    return path


@register("camera", "demo")
def _build_demo_camera(config: Mapping[str, Any]) -> ReplayCamera:
    video = demo_video(DemoCameraConfig.from_mapping(config))
    return ReplayCamera(ReplayCameraConfig(path=str(video), loop=True))
