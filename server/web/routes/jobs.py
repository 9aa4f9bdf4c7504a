"""Generation jobs and their progress."""

from __future__ import annotations

from fastapi import APIRouter

from server.web.deps import StoreDep
from server.web.routes.params import BeforeQuery, IdPath, IdQuery, LimitQuery
from server.web.routes.serialize import job_json
from server.web.schemas.records import JobBody

router = APIRouter(prefix="/api/jobs", tags=["jobs"])


@router.get("")
def list_jobs(
    store: StoreDep,
    limit: LimitQuery = 50,
    before: BeforeQuery = None,
    component_id: IdQuery = None,
) -> list[JobBody]:
    """Jobs newest first, a page at a time: the next page is `?before=<last id>`."""
    jobs = store.list_jobs(component_id, limit=limit, before=before)
    return [JobBody.model_validate(job_json(j)) for j in jobs]


@router.get("/{job_id}")
def get_job(job_id: IdPath, store: StoreDep) -> JobBody:
    job = store.get_job(job_id)  # NotFoundError: 404
    count = store.job_ats_count(job_id) if job.status == "done" else None
    return JobBody.model_validate(job_json(job, count))
