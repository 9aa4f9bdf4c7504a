"""One episode's recorder: the control cycle only enqueues, a writer thread does the disk work.

`offer_cycle` is the loop's sink (server/teleop/control_cycle.py): it puts a reference on a
bounded queue and returns; when the queue is full the sample is dropped and counted. The writer
thread turns samples into JSON lines and flushes each one (docs/episode_format.md), so a crash
loses at most the sample being written. Counters per stream ("cycles", "measured", "frames"):
written, dropped (queue full) and late (written more than `late_after_s` after it was taken).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server.demos import episode_file
from server.demos.errors import DemoError
from server.teleop.records import CycleSample

logger = logging.getLogger(__name__)

STREAMS = ("cycles", "measured", "frames")
_STOP = object()


@dataclass(frozen=True)
class RecorderConfig:
    """`queue_size`: samples and frames waiting for the writer; `late_after_s`: a sample
    written later than this after it was taken counts as late."""

    queue_size: int = 4096
    late_after_s: float = 1.0

    def __post_init__(self) -> None:
        if self.queue_size < 1 or not self.late_after_s > 0:
            raise DemoError(
                "recorder: queue_size must be >= 1 and late_after_s > 0, "
                f"got {self.queue_size} and {self.late_after_s}"
            )


@dataclass(frozen=True)
class RecordingSummary:
    """What a closed recorder wrote: cycle samples, frames, the span of the samples (s) and
    the per-stream counters."""

    samples: int
    frames: int
    duration_s: float
    counts: dict[str, dict[str, int]]


class EpisodeRecorder:
    """Writes one episode directory; `start()`, the `offer_*` methods (any thread), `close()`."""

    def __init__(
        self,
        directory: Path,
        header: dict[str, Any],
        config: RecorderConfig | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.directory, self._clock = Path(directory), clock
        self.config = config or RecorderConfig()
        self._header = header
        self._queue: queue.Queue[Any] = queue.Queue(self.config.queue_size)
        self._counts = {s: {"written": 0, "dropped": 0, "late": 0} for s in STREAMS}
        self._first: float | None = None
        self._last: float | None = None
        self._thread: threading.Thread | None = None
        self._closed = False

    def start(self) -> None:
        (self.directory / episode_file.FRAME_DIR).mkdir(parents=True, exist_ok=True)
        episode_file.write_header(self.directory, self._header)
        self._thread = threading.Thread(target=self._write, name="demo-writer", daemon=True)
        self._thread.start()

    # -- producers (never block) --------------------------------------------------------------

    def _offer(self, stream: str, item: tuple[Any, ...]) -> None:
        try:
            self._queue.put_nowait(item)
        except queue.Full:
            self._counts[stream]["dropped"] += 1

    def offer_cycle(self, sample: CycleSample) -> None:
        """The control loop's sink: enqueue one cycle's sample."""
        self._offer("cycles", ("cycles", sample.at, sample))

    def offer_measured(self, at: float, arm: Any, hand: Any) -> None:
        """A robot-state reading (arm rad, hand pulses) taken at `at` (monotonic s)."""
        self._offer("measured", ("measured", at, (arm, hand)))

    def offer_frame(self, at: float, camera_index: int, jpeg: bytes) -> None:
        """A (downsampled) camera frame captured at `at` (monotonic s), as JPEG bytes."""
        self._offer("frames", ("frames", at, (camera_index, jpeg)))

    # -- writer ---------------------------------------------------------------------------------

    def _write(self) -> None:
        samples_path = self.directory / episode_file.SAMPLES
        frames_path = self.directory / episode_file.FRAMES
        with samples_path.open("ab") as samples, frames_path.open("ab") as frames:
            while True:
                item = self._queue.get()
                if item is _STOP:
                    return
                stream, at, payload = item
                try:
                    self._write_one(stream, at, payload, samples, frames)
                except Exception:  # the writer must outlive one bad sample
                    logger.exception("demo recorder: a %s sample was not written", stream)
                    self._counts[stream]["dropped"] += 1
                    continue
                counts = self._counts[stream]
                counts["written"] += 1
                if self._clock() - at > self.config.late_after_s:
                    counts["late"] += 1

    def _write_one(self, stream: str, at: float, payload: Any, samples: Any, frames: Any) -> None:
        if stream == "cycles":
            samples.write(episode_file.encode_line(episode_file.cycle_record(payload)))
            samples.flush()
            self._first = at if self._first is None else self._first
            self._last = at
        elif stream == "measured":
            samples.write(episode_file.encode_line(episode_file.measured_record(at, *payload)))
            samples.flush()
        else:
            camera_index, jpeg = payload
            index = self._counts["frames"]["written"]
            episode_file.write_frame(self.directory, index, jpeg, frames, at, camera_index)

    def close(self) -> RecordingSummary:
        """Write what is queued, stop the writer and say what was recorded."""
        if not self._closed and self._thread is not None:
            self._closed = True
            self._queue.put(_STOP)  # blocks only while the queue is full: the writer drains it
            self._thread.join()
        first, last = self._first, self._last
        counts = {s: dict(c) for s, c in self._counts.items()}
        return RecordingSummary(
            samples=counts["cycles"]["written"],
            frames=counts["frames"]["written"],
            duration_s=0.0 if first is None or last is None else last - first,
            counts=counts,
        )
