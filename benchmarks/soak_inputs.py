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
