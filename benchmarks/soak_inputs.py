"""Faulty operator inputs for the teleoperation soak: a lossy glove stream and a camera that
freezes and sometimes sees garbage (benchmarks/soak_teleop.py)."""

from __future__ import annotations

import math
import random
import socket
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drivers.glove.axis_studio_sender import BvhReplaySender
from sim.transforms import se3


class LossyGloveSender:
    """Replays the demo recording over UDP (looping), dropping `loss` of the datagrams and
    replacing `nan_share` of them by frames whose values are NaN."""

    def __init__(
        self, sender: BvhReplaySender, rng: random.Random, loss: float, nan_share: float
    ) -> None:
        self.sender, self.rng = sender, rng
        self.loss, self.nan_share = loss, nan_share
        self.sent = self.dropped = self.corrupted = 0
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="soak-glove", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)

    def _run(self) -> None:
        period = self.sender.period_s
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            t0, i = time.monotonic(), 0
            while not self._stop.is_set():
                delay = t0 + i * period - time.monotonic()
                if delay > 0:
                    self._stop.wait(delay)
                draw = self.rng.random()
                if draw < self.loss:
                    self.dropped += 1
                else:
                    data = self.sender.datagram(i)
                    if draw < self.loss + self.nan_share:
                        data = _with_nan(data)
                        self.corrupted += 1
                    sock.sendto(data, self.sender.target)
                    self.sent += 1
                i += 1


def _with_nan(datagram: bytes) -> bytes:
    """The (binary) datagram with its last float32 value set to NaN."""
    return datagram[:-4] + np.array([np.nan], dtype=np.float32).tobytes()


@dataclass
class WristObservation:
    stamp: float
    camera_T_wrist: np.ndarray
    frame_index: int
    timings: dict[str, float] = field(default_factory=dict)


class ScriptedWrist:
    """A 30 Hz camera seeing the wrist trace a slow circle (radius `radius` m, one turn per
    `period` s) 0.6 m in front of it. `freeze(seconds)` stops the frames (a frozen camera);
    `nan_share` of the observations carry NaN poses."""

    def __init__(
        self,
        rng: random.Random,
        nan_share: float = 0.01,
        fps: float = 30.0,
        radius: float = 0.02,
        period: float = 8.0,
    ) -> None:
        self.rng, self.nan_share, self.frame_s = rng, nan_share, 1.0 / fps
        self.radius, self.period = radius, period
        self.rejections: Counter[str] = Counter()
        self.observations = self.corrupted = 0
        self.freezes: list[tuple[float, float]] = []  # (start, end) monotonic s
        self._frozen_until = -math.inf
        self._next = time.monotonic()
        self._t0 = self._next
        self._index = 0

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def freeze(self, seconds: float) -> None:
        now = time.monotonic()
        self._frozen_until = now + seconds
        self.freezes.append((now, now + seconds))

    def thaw(self) -> None:
        """End the current freeze now."""
        now = time.monotonic()
        if self.freezes and self._frozen_until > now:
            self.freezes[-1] = (self.freezes[-1][0], now)
        self._frozen_until = min(self._frozen_until, now)

    def next_observation(self, timeout: float) -> WristObservation | None:
        deadline = time.monotonic() + timeout
        while True:
            now = time.monotonic()
            wait = self._next - now
            if wait > 0:
                if now + wait > deadline:
                    time.sleep(max(0.0, deadline - now))
                    return None
                time.sleep(wait)
            self._next = max(self._next + self.frame_s, time.monotonic() - self.frame_s)
            stamp = time.monotonic()
            if stamp < self._frozen_until:
                continue  # frozen: no frame
            self._index += 1
            return self._observe(stamp)

    def _observe(self, stamp: float) -> WristObservation:
        angle = 2.0 * math.pi * (stamp - self._t0) / self.period
        position = [self.radius * math.cos(angle), self.radius * math.sin(angle), 0.6]
        pose = se3(None, position)
        if self.rng.random() < self.nan_share:
            pose = pose.copy()
            pose[0, 3] = math.nan
            self.corrupted += 1
        self.observations += 1
        return WristObservation(stamp, pose, self._index)


class TrackedCamera:
    """The console's camera path as the soak's wrist source: a replayed video of a real hand
    photo moving on a circle -> MediaPipe -> PnP -> filter -> wrist channel, in the tracking
    process (server/teleop/tracking_process.py). `freeze(seconds)` drops its observations (a
    camera that stopped, as the loop sees it); no NaN poses are injected (the tracker's own
    checks reject what the model gets wrong)."""

    def __init__(self, video_dir: Path) -> None:
        import cv2

        from assets import asset_path
        from drivers.camera.synthetic_video import circle_path, write_video
        from mapping.arm_ik import ArmIK
        from mapping.arm_kinematics import base_T_palm
        from mapping.camera_intrinsics import estimate_intrinsics
        from mapping.hand_landmarks import HandLandmarkerConfig
        from mapping.workspace import WorkspaceMap
        from mapping.wrist_tracker import WristTrackerConfig
        from server.teleop.tracking_process import TrackingProcess
        from server.teleop.wrist_channel import WristChannelParts

        photo = cv2.imread(str(asset_path("camera", "hand_photo.jpg")))
        path = circle_path(300, radius_px=40.0, angle_deg=8.0)
        video = write_video(video_dir / "hand.avi", photo, path, fps=30.0)
        config = WristTrackerConfig(landmarks=HandLandmarkerConfig(model="lite"))
        self.tracking = TrackingProcess(
            {"type": "replay", "path": str(video), "loop": True},
            estimate_intrinsics(640, 480, 60.0),
            config,
            channel=WristChannelParts(WorkspaceMap(), ArmIK(), base_T_palm),
        )
        self.channel = self.tracking.channel
        self.observations = self.corrupted = 0
        self._frozen_until = -math.inf

    @property
    def rejections(self) -> Counter[str]:
        return self.tracking.rejections

    def start(self) -> None:
        self.tracking.start()

    def stop(self) -> None:
        self.tracking.stop()

    def freeze(self, seconds: float) -> None:
        self._frozen_until = time.monotonic() + seconds

    def thaw(self) -> None:
        self._frozen_until = min(self._frozen_until, time.monotonic())

    def next_observation(self, timeout: float) -> Any | None:
        observation = self.tracking.next_observation(timeout)
        if observation is None or time.monotonic() < self._frozen_until:
            return None
        self.observations += 1
        return observation
