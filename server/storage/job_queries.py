"""Generation jobs in the Store: created, started, progressed, finished or failed."""

from __future__ import annotations

import logging
from collections.abc import Sequence
from typing import Any

from sqlalchemy import select, update

from server.storage import convert
from server.storage.base import StoreBase
from server.storage.models import ComponentRow, GenerationJobRow, utc_now
from server.storage.records import JobRecord

logger = logging.getLogger(__name__)

ACTIVE_STATUSES = ("queued", "running")


class JobQueries(StoreBase):
    """The generation_jobs table."""

    # --- generation jobs ---------------------------------------------------------------------
    def create_job(self, component_id: int, trials_total: int) -> JobRecord:
        with self._transaction() as session:
            self._get(session, ComponentRow, component_id)
            row = GenerationJobRow(
                component_id=component_id, status="queued", trials_total=trials_total
            )
            session.add(row)
            session.flush()
            return convert.job_record(row)

    def start_job(self, job_id: int) -> JobRecord:
        return self._update_job(job_id, status="running", started_at=utc_now())

    def update_job_progress(
        self, job_id: int, trials_done: int, trials_total: int, caging_so_far: int
    ) -> JobRecord:
        """Record progress; the first call with caging trials sets `first_at_visible_at`."""
        with self._transaction() as session:
            row = self._get(session, GenerationJobRow, job_id)
            row.trials_done, row.trials_total = trials_done, trials_total
            row.caging_so_far = caging_so_far
            if caging_so_far > 0 and row.first_at_visible_at is None:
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

    def get_job(self, job_id: int) -> JobRecord:
        with self._transaction() as session:
            return convert.job_record(self._get(session, GenerationJobRow, job_id))

    def list_jobs(
        self,
        component_id: int | None = None,
        statuses: Sequence[str] | None = None,
        limit: int | None = None,
    ) -> list[JobRecord]:
        """Jobs, newest first, optionally of one component and/or with the given statuses."""
        query = select(GenerationJobRow).order_by(GenerationJobRow.id.desc()).limit(limit)
        if component_id is not None:
            query = query.where(GenerationJobRow.component_id == component_id)
        if statuses is not None:
            query = query.where(GenerationJobRow.status.in_(list(statuses)))
        with self._transaction() as session:
            return [convert.job_record(r) for r in session.scalars(query)]

    def mark_interrupted_jobs_failed(
        self, message: str = "interrupted: the server stopped before the job finished"
    ) -> list[int]:
        """Mark jobs left queued or running (by a crash or a stop) as failed; returns their ids.

        Their ATs were never half-written: a set is saved in one transaction.
        """
        with self._transaction() as session:
            ids = list(
                session.scalars(
                    select(GenerationJobRow.id).where(GenerationJobRow.status.in_(ACTIVE_STATUSES))
                )
            )
            if ids:
                session.execute(
                    update(GenerationJobRow)
                    .where(GenerationJobRow.id.in_(ids))
                    .values(status="failed", message=message, finished_at=utc_now())
                )
        if ids:
            logger.warning("marked interrupted generation jobs %s as failed", ids)
        return ids
