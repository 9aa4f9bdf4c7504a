"""Generation jobs and their progress."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException

from server.storage import NotFoundError
from server.web.deps import ConsoleDep
from server.web.routes.params import BeforeQuery, IdPath, IdQuery, LimitQuery
from server.web.routes.serialize import job_json
from server.web.schemas.records import JobBody

router = APIRouter(prefix="/api/jobs", tags=["jobs"])


@router.get("")
def list_jobs(
    console: ConsoleDep,
    limit: LimitQuery = 50,
    before: BeforeQuery = None,
    component_id: IdQuery = None,
) -> list[JobBody]:
    """Jobs newest first, a page at a time: the next page is `?before=<last id>`."""
    jobs = console.store.list_jobs(component_id, limit=limit, before=before)
    return [JobBody.model_validate(job_json(j)) for j in jobs]


@router.get("/{job_id}")
def get_job(job_id: IdPath, console: ConsoleDep) -> JobBody:
    try:
        job = console.store.get_job(job_id)
    except NotFoundError as e:
        raise HTTPException(404, str(e)) from e
    count = console.store.job_ats_count(job_id) if job.status == "done" else None
    return JobBody.model_validate(job_json(job, count))
