"""Replay glove: plays a recorded BVH file in-process at its frame rate (no network)."""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from drivers.errors import DriverConfigError, DriverError
from drivers.glove import bvh_file
from drivers.glove.axis_skeleton import HANDS, JOINT_NAMES, finger_joints, hand_angles
from drivers.glove.glove import GloveDriver, GloveFrame
from drivers.registry import register, reject_unknown_keys

logger = logging.getLogger(__name__)


def finger_euler_from_bvh(bvh: bvh_file.BvhFile, hand: str = "right") -> tuple[np.ndarray, str]:
    """(frames, 5, 3, 3) Euler angles (deg) of the finger joints and their rotation order."""
    names = bvh.joint_names()
    wanted = [JOINT_NAMES[int(j)] for j in finger_joints(hand).ravel()]
    missing = [n for n in wanted if n not in names]
    if missing:
        raise bvh_file.BvhFileError(f"BVH file lacks the {hand} hand joints {missing}")
    index = [names.index(n) for n in wanted]
    orders = {bvh.rotation_order(i) for i in index}
    if len(orders) != 1 or len(next(iter(orders))) != 3:
        raise bvh_file.BvhFileError(f"finger joints need one 3-axis rotation order, got {orders}")
    cols = np.stack([bvh.rotation_columns(i) for i in index])  # (15, 3)
    euler = bvh.motion[:, cols].reshape(bvh.n_frames, 5, 3, 3)
    return euler, orders.pop()


@dataclass(frozen=True)
class SimGloveConfig:
    """Replay settings: BVH `path` (default: the demo recording), hand, looping, speed factor."""

    path: str | None = None
    hand: str = "right"
    loop: bool = True
    speed: float = 1.0

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> SimGloveConfig:
        """Validate a registry config mapping (without its `type` key)."""
        reject_unknown_keys(cls, config, "replay glove")
        cfg = cls(**config)
        if cfg.hand not in HANDS:
            raise DriverConfigError(f"glove hand must be one of {HANDS}, got {cfg.hand!r}")
        if not 0 < cfg.speed <= 100:
            raise DriverConfigError(f"speed must be in (0, 100], got {cfg.speed}")
        return cfg


class SimGlove(GloveDriver):
    """Plays the frames of a BVH file as if they were arriving live (frame i due at t0 + i*dt)."""

    def __init__(self, config: SimGloveConfig | None = None) -> None:
        self.config = config or SimGloveConfig()
        self._t0: float | None = None
        self._theta = self._abduction = self._rotation = np.empty(0)
        self._dt = 0.0

    @property
    def is_connected(self) -> bool:
        return self._t0 is not None

    @property
    def n_frames(self) -> int:
        """Frames in the loaded file (0 before connect)."""
        return len(self._rotation)

    def connect(self) -> None:
        if self._t0 is not None:
            return
        path = Path(self.config.path) if self.config.path else bvh_file.default_demo_bvh_path()
        try:
            bvh = bvh_file.read(path)
        except bvh_file.BvhFileError as e:
            raise DriverError(f"cannot replay glove recording: {e}") from e
        if bvh.n_frames == 0:
            raise DriverError(f"glove recording {path} has no frames")
        euler, order = finger_euler_from_bvh(bvh, self.config.hand)
        self._theta, self._abduction, self._rotation = hand_angles(euler, order, self.config.hand)
        self._dt = bvh.frame_time / self.config.speed
        self._t0 = time.monotonic()
        logger.info("replaying %s: %d frames at %.1f Hz", path, bvh.n_frames, 1 / self._dt)

    def disconnect(self) -> None:
        self._t0 = None

    def latest_frame(self, now: float | None = None) -> GloveFrame | None:
        """The frame due at `now` (monotonic s); holds the last one at the end unless looping."""
        if self._t0 is None:
            return None
        now = time.monotonic() if now is None else now
        index = max(0, math.floor((now - self._t0) / self._dt))
        n = len(self._rotation)
        if not self.config.loop:
            index = min(index, n - 1)
        row = index % n
        return GloveFrame(
            theta_h=self._theta[row],
            abduction=self._abduction[row],
            thumb_rotation=float(self._rotation[row]),
            frame_index=index,
            stamp=self._t0 + index * self._dt,
        )


@register("glove", "replay")
def _build_sim_glove(config: Mapping[str, Any]) -> SimGlove:
    return SimGlove(SimGloveConfig.from_mapping(config))
