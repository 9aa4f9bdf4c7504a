"""Generation jobs in the Store: created, claimed, progressed, finished or failed.

Several consoles may share one database. A job belongs to the console that queued it (`owner`,
see server/jobs/runner.py's `job_owner`); it is claimed atomically (a conditional UPDATE, and on
PostgreSQL `FOR UPDATE SKIP LOCKED` when picking the next queued one), so no job is ever run by
two workers; a running console refreshes its jobs' `heartbeat_at`, and jobs whose console
stopped refreshing them, or restarted, are failed, never left "running".
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from datetime import timedelta
from typing import Any

from sqlalchemy import ColumnElement, false, or_, select, update

from server.storage import convert
from server.storage.base import StoreBase, idempotent_read
from server.storage.errors import StorageError
from server.storage.models import ComponentRow, GenerationJobRow, utc_now
from server.storage.records import JobRecord

logger = logging.getLogger(__name__)

ACTIVE_STATUSES = ("queued", "running")


class JobQueries(StoreBase):
    """The generation_jobs table."""

    # --- generation jobs ---------------------------------------------------------------------
    def create_job(
        self, component_id: int, trials_total: int, owner: str | None = None
    ) -> JobRecord:
        """A queued job of `owner` (the console that will run it; None: any)."""
        with self._transaction() as session:
            self._get(session, ComponentRow, component_id)
            row = GenerationJobRow(
                component_id=component_id, status="queued", trials_total=trials_total,
                owner=owner, heartbeat_at=utc_now(),
            )  # fmt: skip
            session.add(row)
            session.flush()
            return convert.job_record(row)

    def claim_job(self, job_id: int, owner: str | None = None) -> JobRecord | None:
        """Mark the queued job `job_id` running for `owner`, atomically: None if it is not
        queued any more (another worker claimed it, or it was failed meanwhile)."""
        return self._claim(GenerationJobRow.id == job_id, owner)

    def claim_next_job(self, owner: str | None = None) -> JobRecord | None:
        """Claim the oldest queued job (of any owner), or None when none is queued. Concurrent
        callers, in this process or others, each get a different job."""
        oldest = (
            select(GenerationJobRow.id)
            .where(GenerationJobRow.status == "queued")
            .order_by(GenerationJobRow.id)
            .limit(1)
            .with_for_update(skip_locked=True)  # PostgreSQL; SQLite serialises writers itself
            .scalar_subquery()
        )
        return self._claim(GenerationJobRow.id == oldest, owner)

    def _claim(self, which: ColumnElement[bool], owner: str | None) -> JobRecord | None:
        now = utc_now()
        with self._transaction() as session:
            claimed = session.execute(
                update(GenerationJobRow)
                .where(which, GenerationJobRow.status == "queued")
                .values(status="running", started_at=now, heartbeat_at=now, owner=owner)
                .returning(GenerationJobRow.id)
                .execution_options(synchronize_session=False)
            ).scalar()
            if claimed is None:
                return None
            return convert.job_record(self._get(session, GenerationJobRow, claimed))

    def start_job(self, job_id: int, owner: str | None = None) -> JobRecord:
        """`claim_job`, raising StorageError if the job is not queued."""
        job = self.claim_job(job_id, owner)
        if job is None:
            status = self.get_job(job_id).status
            raise StorageError(f"job {job_id} is {status}, not queued: it cannot be started")
        return job

    def heartbeat_jobs(self, owner: str) -> int:
        """Refresh `heartbeat_at` of `owner`'s queued and running jobs; returns how many."""
        with self._transaction() as session:
            result = session.execute(
                update(GenerationJobRow)
                .where(GenerationJobRow.owner == owner)
                .where(GenerationJobRow.status.in_(ACTIVE_STATUSES))
                .values(heartbeat_at=utc_now())
                .execution_options(synchronize_session=False)
            )
            return int(result.rowcount or 0)

    def update_job_progress(
        self, job_id: int, trials_done: int, trials_total: int, caging_so_far: int
    ) -> JobRecord:
        with self._transaction() as session:
            row = self._get(session, GenerationJobRow, job_id)
            row.trials_done, row.trials_total = trials_done, trials_total
            row.caging_so_far = caging_so_far
            session.flush()
            return convert.job_record(row)

    def note_ats_shown(self, job_id: int) -> JobRecord:
        """The job's ATs are being shown in the consoles: the first call sets
        `first_at_visible_at` to now, later ones leave it."""
        with self._transaction() as session:
            row = self._get(session, GenerationJobRow, job_id)
            if row.first_at_visible_at is None:
                row.first_at_visible_at = utc_now()
            session.flush()
            return convert.job_record(row)

    def finish_job(self, job_id: int, message: str = "") -> JobRecord:
        return self._update_job(job_id, status="done", message=message, finished_at=utc_now())

    def fail_job(self, job_id: int, message: str) -> JobRecord:
        return self._update_job(job_id, status="failed", message=message, finished_at=utc_now())

    def _update_job(self, job_id: int, **values: Any) -> JobRecord:
        with self._transaction() as session:
            row = self._get(session, GenerationJobRow, job_id)
            for key, value in values.items():
                setattr(row, key, value)
            session.flush()
            return convert.job_record(row)

    @idempotent_read
    def get_job(self, job_id: int) -> JobRecord:
        with self._transaction() as session:
            return convert.job_record(self._get(session, GenerationJobRow, job_id))

    @idempotent_read
    def list_jobs(
        self,
        component_id: int | None = None,
        statuses: Sequence[str] | None = None,
        limit: int | None = None,
        before: int | None = None,
    ) -> list[JobRecord]:
        """Jobs, newest first, optionally of one component and/or with the given statuses;
        a page: at most `limit`, with ids below `before` (the last id of the previous page)."""
        query = select(GenerationJobRow).order_by(GenerationJobRow.id.desc()).limit(limit)
        if before is not None:
            query = query.where(GenerationJobRow.id < before)
        if component_id is not None:
            query = query.where(GenerationJobRow.component_id == component_id)
        if statuses is not None:
            query = query.where(GenerationJobRow.status.in_(list(statuses)))
        with self._transaction() as session:
            return [convert.job_record(r) for r in session.scalars(query)]

    def mark_interrupted_jobs_failed(
        self,
        message: str = "interrupted: the server stopped before the job finished",
        *,
        owner: str | None = None,
        stale_after_s: float | None = None,
    ) -> list[int]:
        """Mark jobs left queued or running (by a crash or a stop) as failed; returns their ids.

        With neither `owner` nor `stale_after_s`: every queued or running job (one console per
        database). Otherwise only those no live console runs: of `owner` (this console's
        previous run), of no owner, or whose heartbeat is older than `stale_after_s` seconds
        (a console that stopped without coming back). Their ATs were never half-written: a set
        is saved in one transaction.
        """
        abandoned: ColumnElement[bool] = false()
        if owner is None and stale_after_s is None:
            abandoned = GenerationJobRow.status.in_(ACTIVE_STATUSES)
        else:
            conditions = [GenerationJobRow.owner.is_(None)]
            if owner is not None:
                conditions.append(GenerationJobRow.owner == owner)
            if stale_after_s is not None:
                limit = utc_now() - timedelta(seconds=stale_after_s)
                conditions += [
                    GenerationJobRow.heartbeat_at.is_(None),
                    GenerationJobRow.heartbeat_at < limit,
                ]
            abandoned = or_(*conditions)
        with self._transaction() as session:
            ids = sorted(
                session.execute(
                    update(GenerationJobRow)
                    .where(GenerationJobRow.status.in_(ACTIVE_STATUSES), abandoned)
                    .values(status="failed", message=message, finished_at=utc_now())
                    .returning(GenerationJobRow.id)
                    .execution_options(synchronize_session=False)
                ).scalars()
            )
        if ids:
            logger.warning("marked interrupted generation jobs %s as failed", ids)
        return ids
