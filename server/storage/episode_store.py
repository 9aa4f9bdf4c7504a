"""Recorded demonstration episodes in the database: opened when recording starts, closed with
their outcome, listed for replay and export (their samples live in files, server/demos/)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime
from typing import Any

from sqlalchemy import select

from server.storage.base import idempotent_read
from server.storage.convert import aware
from server.storage.errors import NotFoundError, StorageError
from server.storage.models import ATRow, EpisodeRow, ExtractionTrialRow, utc_now
from server.storage.store import Store

OUTCOMES = ("success", "failure")


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode as stored: `directory` is relative to the data dir; `outcome` "success",
    "failure" or None (stopped, or re-targeted, before a trial was recorded); `counts` holds
    the recorder's per-stream counters (written, dropped, late); duration in s."""

    id: int
    directory: str
    operator: str
    at_id: int | None
    at_key: str | None
    component: str | None
    trial_id: int | None
    outcome: str | None
    note: str
    samples: int
    frames: int
    duration_s: float
    counts: dict[str, Any]
    complete: bool
    started_at: datetime
    ended_at: datetime | None

    @property
    def open(self) -> bool:
        return self.ended_at is None


def _record(row: EpisodeRow) -> EpisodeRecord:
    return EpisodeRecord(
        id=row.id, directory=row.directory, operator=row.operator, at_id=row.at_id,
        at_key=row.at_key, component=row.component, trial_id=row.trial_id, outcome=row.outcome,
        note=row.note, samples=row.samples, frames=row.frames, duration_s=row.duration_s,
        counts=dict(row.counts or {}), complete=row.complete,
        started_at=aware(row.started_at) or utc_now(), ended_at=aware(row.ended_at),
    )  # fmt: skip


class EpisodeStore:
    """Episodes on top of a Store (same database, own short transactions)."""

    def __init__(self, store: Store) -> None:
        self._store = store

    def open_episode(
        self,
        directory: str,
        operator: str,
        at_id: int | None,
        at_key: str | None = None,
        component: str | None = None,
    ) -> EpisodeRecord:
        """A new, open episode (not complete until `close_episode`)."""
        with self._store._transaction() as session:
            if at_id is not None:
                self._store._get(session, ATRow, at_id)
            row = EpisodeRow(
                directory=directory, operator=operator, at_id=at_id, at_key=at_key,
                component=component, complete=False, counts={},
            )  # fmt: skip
            session.add(row)
            session.flush()
            return _record(row)

    def close_episode(
        self,
        episode_id: int,
        *,
        samples: int,
        frames: int,
        duration_s: float,
        counts: dict[str, Any],
        complete: bool,
        outcome: str | None = None,
        note: str = "",
        trial_id: int | None = None,
    ) -> EpisodeRecord:
        """Close an episode with what was recorded and how it ended."""
        if outcome is not None and outcome not in OUTCOMES:
            raise StorageError(f"outcome must be one of {OUTCOMES} or None, got {outcome!r}")
        with self._store._transaction() as session:
            row = self._store._get(session, EpisodeRow, episode_id)
            if trial_id is not None:
                self._store._get(session, ExtractionTrialRow, trial_id)
            row.samples, row.frames, row.duration_s = samples, frames, float(duration_s)
            row.counts, row.complete = dict(counts), complete
            row.outcome, row.note, row.trial_id = outcome, note, trial_id
            row.ended_at = utc_now()
            session.flush()
            return _record(row)

    def set_note(self, episode_id: int, note: str) -> EpisodeRecord:
        with self._store._transaction() as session:
            row = self._store._get(session, EpisodeRow, episode_id)
            row.note = note
            session.flush()
            return _record(row)

    @idempotent_read
    def get_episode(self, episode_id: int) -> EpisodeRecord:
        with self._store._transaction() as session:
            return _record(self._store._get(session, EpisodeRow, episode_id))

    @idempotent_read
    def get_episodes(self, episode_ids: Sequence[int]) -> list[EpisodeRecord]:
        """The episodes in the order asked; NotFoundError naming every unknown id."""
        with self._store._transaction() as session:
            rows = {
                r.id: r
                for r in session.scalars(select(EpisodeRow).where(EpisodeRow.id.in_(episode_ids)))
            }
            missing = [i for i in episode_ids if i not in rows]
            if missing:
                raise NotFoundError(f"no episodes with ids {missing}")
            return [_record(rows[i]) for i in episode_ids]

    @idempotent_read
    def list_episodes(
        self, limit: int | None = None, before: int | None = None
    ) -> list[EpisodeRecord]:
        """Episodes, newest first; a page: at most `limit`, ids below `before`."""
        query = select(EpisodeRow).order_by(EpisodeRow.id.desc()).limit(limit)
        if before is not None:
            query = query.where(EpisodeRow.id < before)
        with self._store._transaction() as session:
            return [_record(r) for r in session.scalars(query)]

    @idempotent_read
    def open_episodes(self) -> list[EpisodeRecord]:
        """Episodes never closed (their recorder stopped by a crash), oldest first."""
        query = select(EpisodeRow).where(EpisodeRow.ended_at.is_(None)).order_by(EpisodeRow.id)
        with self._store._transaction() as session:
            return [_record(r) for r in session.scalars(query)]


__all__ = ["OUTCOMES", "EpisodeRecord", "EpisodeStore"]
