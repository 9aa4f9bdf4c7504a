"""A generation job's progress as the runner reports it: the job event sent to the consoles, and
the throttled progress callback that writes the job row (split from server/jobs.py)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

from server.storage import JobRecord, Store


def job_event(job: JobRecord) -> dict[str, Any]:
    return {
        "type": "job",
        "job_id": job.id,
        "component_id": job.component_id,
        "status": job.status,
        "trials_done": job.trials_done,
        "trials_total": job.trials_total,
        "caging": job.caging_so_far,
        "message": job.message,
    }


class JobProgress:
    """The progress callback of one run: writes the job row and emits an event at most every
    `interval` s (and at once when the first caging trial appears)."""

    def __init__(
        self,
        store: Store,
        job_id: int,
        interval: float,
        emit: Callable[[dict[str, Any]], None],
    ) -> None:
        self.store, self.job_id, self.interval, self._emit = store, job_id, interval, emit
        self.last_write = -float("inf")
        self.latest: tuple[int, int, int] | None = None
        self.written: tuple[int, int, int] | None = None

    def __call__(self, done: int, total: int, caging: int) -> None:
        first_caging = caging > 0 and (self.written is None or self.written[2] == 0)
        self.latest = (done, total, caging)
        if first_caging or time.monotonic() - self.last_write >= self.interval:
            self.flush()

    def flush(self) -> None:
        if self.latest is None or self.latest == self.written:
            return
        job = self.store.update_job_progress(self.job_id, *self.latest)
        self.written, self.last_write = self.latest, time.monotonic()
        self._emit(job_event(job))


__all__ = ["JobProgress", "job_event"]
