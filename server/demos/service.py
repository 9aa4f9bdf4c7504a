"""Demonstrations as the console records them: one episode at a time while teleoperation runs.

An episode starts when teleoperation starts, and again whenever the target lock changes or a
trial outcome is recorded while it runs; it ends with that outcome (or none: re-targeted,
stopped). It names the operator console that started teleoperation and the locked AT with its
scores. Episodes left open by a crash are closed at the next start as incomplete, up to their
last complete sample (`recover`).
"""

from __future__ import annotations

import logging
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from server.demos import episode_data, episode_file
from server.demos.errors import DemoError
from server.demos.recorder import EpisodeRecorder, RecorderConfig
from server.storage import ExtractionTrial, Store
from server.storage.episode_store import EpisodeRecord, EpisodeStore

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class EpisodeTarget:
    """The locked AT an episode aims at, with its scores (d_h in m, ...)."""

    at_id: int
    at_key: str
    component: str | None
    scores: dict[str, Any] = field(default_factory=dict)


class DemoService:
    """Opens, switches and closes episodes; `started(loop, operator)` / `stopped()` are the
    teleoperation service's hooks, `retarget()` and `outcome()` the console's."""

    def __init__(
        self,
        store: Store,
        target: Callable[[], EpisodeTarget | None] = lambda: None,
        config: RecorderConfig | None = None,
        enabled: bool = True,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.data_dir = store.data_dir
        self.episodes = EpisodeStore(store)
        self._target, self.config, self.enabled = target, config or RecorderConfig(), enabled
        self._clock = clock
        self._lock = threading.RLock()
        self._loop: Any = None
        self._operator = ""
        self._recorder: EpisodeRecorder | None = None
        self._episode: EpisodeRecord | None = None
        self.on_change: Callable[[], None] = lambda: None  # an episode opened or closed

    # -- the teleoperation service's hooks ---------------------------------------------------

    def started(self, loop: Any, operator: str) -> None:
        """Teleoperation started by `operator`: record its cycles (and camera frames)."""
        if not self.enabled:
            return
        with self._lock:
            self._loop, self._operator = loop, operator
            self._open()
            source = getattr(loop, "wrist_source", None)
            if source is not None and hasattr(source, "on_frame"):
                source.on_frame = self._frame

    def stopped(self) -> None:
        """Teleoperation stopped: the episode ends without an outcome."""
        with self._lock:
            self._close(None, "")
            source = getattr(self._loop, "wrist_source", None)
            if source is not None and getattr(source, "on_frame", None) == self._frame:
                source.on_frame = None
            self._loop = None

    # -- the console's events ----------------------------------------------------------------

    def retarget(self) -> None:
        """The lock changed: while recording, the episode ends and one for the new AT starts."""
        with self._lock:
            if self._recorder is not None:
                self._close(None, "")
                self._open()

    def outcome(self, trial: ExtractionTrial) -> EpisodeRecord | None:
        """A trial was recorded: the episode ends with its outcome and note, the next starts."""
        with self._lock:
            if self._recorder is None:
                return None
            closed = self._close("success" if trial.success else "failure", trial.note, trial.id)
            self._open()
            return closed

    def offer_measured(self, arm: Any, hand: Any) -> None:
        """A robot-state reading (arm rad, hand pulses) from the console's robot view."""
        recorder = self._recorder
        if recorder is not None:
            recorder.offer_measured(self._clock(), arm, hand)

    def _frame(self, at: float, camera_index: int, jpeg: bytes) -> None:
        recorder = self._recorder
        if recorder is not None:
            recorder.offer_frame(at, camera_index, jpeg)

    @property
    def recording(self) -> EpisodeRecord | None:
        """The episode being recorded, or None."""
        return self._episode

    # -- episodes ----------------------------------------------------------------------------

    def _open(self) -> None:
        target = self._target()
        stamp = datetime.now(UTC).strftime("%Y%m%dT%H%M%S")
        directory = f"{episode_file.EPISODES_DIR}/{stamp}-{secrets.token_hex(3)}"
        record = self.episodes.open_episode(
            directory,
            self._operator,
            target.at_id if target else None,
            target.at_key if target else None,
            target.component if target else None,
        )
        header = {
            "episode_id": record.id,
            "started_at": record.started_at.isoformat(),
            "operator": self._operator,
            "target": asdict(target) if target else None,
            "recorder": asdict(self.config),
            "clock": "time.monotonic (s)",
        }
        recorder = EpisodeRecorder(self.data_dir / directory, header, self.config, self._clock)
        recorder.start()
        self._recorder, self._episode = recorder, record
        if self._loop is not None:
            self._loop.set_sink(recorder.offer_cycle)
        logger.info("recording episode %d (%s)", record.id, directory)
        self._changed()

    def _changed(self) -> None:
        try:
            self.on_change()
        except Exception:  # a panel refresh must not break recording
            logger.exception("episode change listener failed")

    def _close(
        self, outcome: str | None, note: str, trial_id: int | None = None
    ) -> EpisodeRecord | None:
        recorder, record = self._recorder, self._episode
        if recorder is None or record is None:
            return None
        if self._loop is not None:
            self._loop.set_sink(None)
        self._recorder = self._episode = None
        summary = recorder.close()
        closed = self.episodes.close_episode(
            record.id, samples=summary.samples, frames=summary.frames,
            duration_s=summary.duration_s, counts=summary.counts, complete=True,
            outcome=outcome, note=note, trial_id=trial_id,
        )  # fmt: skip
        logger.info("episode %d closed: %d samples, %d frames, %.1f s, outcome %s", record.id,
                    summary.samples, summary.frames, summary.duration_s, outcome)  # fmt: skip
        self._changed()
        return closed

    def recover(self) -> list[int]:
        """Close the episodes a crash left open as incomplete, with what their files hold."""
        recovered = []
        for record in self.episodes.open_episodes():
            try:
                data = episode_data.load(self.data_dir / record.directory)
                samples, frames, duration = data.samples, len(data.frame_files), data.duration_s
                dropped = data.dropped_bytes
            except DemoError as e:
                logger.warning("episode %d: %s", record.id, e)
                samples, frames, duration, dropped = 0, 0, 0.0, 0
            self.episodes.close_episode(
                record.id, samples=samples, frames=frames, duration_s=duration,
                counts={"recovered": True, "dropped_bytes": dropped}, complete=False,
            )  # fmt: skip
            recovered.append(record.id)
        if recovered:
            logger.warning("episodes %s were interrupted: kept as incomplete", recovered)
        return recovered

    def episode_dir(self, record: EpisodeRecord) -> Path:
        return self.data_dir / record.directory
