"""Per-stage latency of the teleoperation loop: bounded recent samples, p50/p99 summaries."""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

import numpy as np

# Stage names, in pipeline order. Durations are seconds; "*_to_*" are end to end, measured
# from the input's own stamp (glove datagram received, camera frame captured).
GLOVE_STAGES: tuple[str, ...] = ("glove_pickup", "lookup", "safety", "hand_write", "glove_to_hand")
CAMERA_STAGES: tuple[str, ...] = (
    "grab",
    "camera_pickup",
    "colour",
    "landmarks",
    "pnp",
    "filter",
    "workspace",
    "ik",
    "safety",
    "arm_write",
    "camera_to_arm",
)


@dataclass(frozen=True)
class StageSummary:
    """Milliseconds over the retained samples of one stage."""

    count: int
    p50_ms: float
    p99_ms: float
    max_ms: float

    def as_dict(self) -> dict[str, float]:
        return {
            "count": self.count,
            "p50_ms": self.p50_ms,
            "p99_ms": self.p99_ms,
            "max_ms": self.max_ms,
        }


class LatencyLog:
    """Thread-safe record of the last `capacity` durations (s) per stage."""

    def __init__(self, capacity: int = 5000) -> None:
        self._capacity = capacity
        self._samples: dict[str, deque[float]] = {}
        self._lock = threading.Lock()

    def record(self, stage: str, seconds: float) -> None:
        with self._lock:
            samples = self._samples.get(stage)
            if samples is None:
                samples = self._samples[stage] = deque(maxlen=self._capacity)
            samples.append(seconds)

    def record_all(self, durations: Mapping[str, float]) -> None:
        for stage, seconds in durations.items():
            self.record(stage, seconds)

    def samples(self, stage: str) -> list[float]:
        with self._lock:
            return list(self._samples.get(stage, ()))

    def summary(self, stages: Iterable[str] | None = None) -> dict[str, StageSummary]:
        """p50/p99/max per stage that has samples (all stages, or those named)."""
        with self._lock:
            names = list(self._samples) if stages is None else list(stages)
            data = {n: np.array(self._samples[n]) for n in names if self._samples.get(n)}
        return {
            name: StageSummary(
                count=len(values),
                p50_ms=float(np.percentile(values, 50) * 1000.0),
                p99_ms=float(np.percentile(values, 99) * 1000.0),
                max_ms=float(values.max() * 1000.0),
            )
            for name, values in data.items()
        }
