"""Components: list, one, and the mesh upload (validated before anything is stored)."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Annotated, Any, TypeVar

import numpy as np
from fastapi import APIRouter, File, Form, HTTPException, UploadFile
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError

from server.console.runtime import ConsoleRuntime
from server.jobs.staleness import parts_added_since
from server.storage import (
    ComponentRecord,
    DatabaseUnavailableError,
    StorageError,
    Store,
)
from server.uploads.form import ComponentUpload
from server.uploads.mesh_probe import MeshParserStalledError, MeshProbeError, MeshSummary
from server.uploads.preview import preview_upload
from server.uploads.staging import StagedMesh, stage_upload
from server.web.deps import ConsoleDep, ParsePoolDep, StoreDep
from server.web.routes.params import IdPath
from server.web.routes.serialize import at_json, component_json, job_json
from server.web.schemas.components import PreviewBody, UploadAccepted
from server.web.schemas.records import ATBody, ComponentWithStaleness, JobBody

T = TypeVar("T")

router = APIRouter(prefix="/api/components", tags=["components"])


def _with_staleness(
    store: Store, component: ComponentRecord, components: list[ComponentRecord]
) -> ComponentWithStaleness:
    """The component with `ats_stale_since`: the parts its latest AT set was generated
    without (server/jobs/staleness.py)."""
    generated_at = store.latest_at_set_time(component.id)
    stale = () if generated_at is None else parts_added_since(generated_at, component, components)
    return ComponentWithStaleness.model_validate(
        component_json(component) | {"ats_stale_since": list(stale)}
    )


@router.get("")
def list_components(store: StoreDep) -> list[ComponentWithStaleness]:
    components = store.list_components()
    return [_with_staleness(store, c, components) for c in components]


@router.get("/{component_id}")
def get_component(component_id: IdPath, store: StoreDep) -> ComponentWithStaleness:
    component = store.get_component(component_id)
    return _with_staleness(store, component, store.list_components())


@router.get("/{component_id}/ats")
def component_ats(component_id: IdPath, store: StoreDep) -> list[ATBody]:
    """The ATs of the component's latest set, best d_h first."""
    store.get_component(component_id)  # NotFoundError: 404
    return [ATBody.model_validate(at_json(a)) for a in store.latest_ats(component_id)]


def _form_error(error: ValidationError) -> str:
    parts = [
        f"{'.'.join(str(p) for p in e['loc']) or 'fields'}: {e['msg']}" for e in error.errors()
    ]
    return "invalid upload fields: " + "; ".join(parts)


def _parse_fields(fields: str) -> ComponentUpload:
    try:
        return ComponentUpload.model_validate(json.loads(fields))
    except json.JSONDecodeError as e:
        raise HTTPException(422, f"'fields' is not valid JSON: {e}") from e
    except ValidationError as e:
        raise HTTPException(422, _form_error(e)) from e


def _busy(message: str, retry_after_s: int) -> HTTPException:
    return HTTPException(503, message, headers={"Retry-After": str(retry_after_s)})


UPLOAD_RESPONSES: dict[int | str, dict[str, Any]] = {
    413: {"description": "the mesh file or the request body is over the size limit"},
    415: {"description": "the file's bytes are no accepted mesh format"},
    422: {"description": "the fields or the mesh were refused; `detail` says why"},
    503: {"description": "the parse queue is full: retry after `Retry-After` seconds"},
}


@router.post("", status_code=202, responses=UPLOAD_RESPONSES)
async def upload_component(
    console: ConsoleDep,
    pool: ParsePoolDep,
    mesh: Annotated[UploadFile, File()],
    fields: Annotated[str, Form()],
) -> UploadAccepted:
    """Upload a mesh with its fields (JSON: name, units, mass, com, position, rpy_deg,
    extraction_direction); on acceptance a generation job starts (202 with its id).

    Meshes are parsed a few at a time (ATCONSOLE_UPLOAD_PARSE_WORKERS) with CPU-time and memory
    limits; further uploads wait in a queue (ATCONSOLE_UPLOAD_PARSE_QUEUE) and beyond it get 503
    with Retry-After."""
    form = _parse_fields(fields)
    record = await _with_probed_upload(
        console, pool, mesh, form, lambda staged, summary: _register(console, form, staged, summary)
    )
    job = console.jobs.submit(record.id)
    await run_in_threadpool(console.targets.component_added, record)
    component = _with_staleness(console.store, record, console.store.list_components())
    return UploadAccepted(
        component=component, job_id=job.id, job=JobBody.model_validate(job_json(job))
    )


@router.post("/preview", responses=UPLOAD_RESPONSES)
async def preview_component(
    console: ConsoleDep,
    pool: ParsePoolDep,
    mesh: Annotated[UploadFile, File()],
    fields: Annotated[str, Form()],
) -> PreviewBody:
    """Check an upload without storing it: the mesh and fields are validated as for an upload,
    the part is drawn at its entered pose in every console (with the appliance frame's axes)
    and the answer says what of the housing or the other parts it would cut into."""
    form = _parse_fields(fields)
    check = await _with_probed_upload(
        console, pool, mesh, form, lambda staged, _: preview_upload(console, form, staged.path)
    )
    return PreviewBody(
        fits=check.fits,
        overlaps=list(check.overlaps),
        nearest=check.nearest,
        gap_mm=None if check.gap_m is None else round(1000 * check.gap_m, 1),
        message=check.message(),
    )


def _register(
    console: ConsoleRuntime, form: ComponentUpload, staged: StagedMesh, summary: MeshSummary
) -> ComponentRecord:
    """Store the parsed mesh as a component (its COM from the form or from the parser)."""
    if form.com is not None and not (
        np.all(np.asarray(form.com) >= np.asarray(summary.bounds_min) - 1e-9)
        and np.all(np.asarray(form.com) <= np.asarray(summary.bounds_max) + 1e-9)
    ):
        raise HTTPException(
            422, "com lies outside the mesh's bounding box (give it in the mesh frame, m)"
        )
    pose = form.appliance_T_object()
    try:
        return console.store.add_uploaded_component(
            form.name,
            staged.path,
            form.mass,
            mesh_suffix=f".{staged.fmt}",
            mesh_units=form.units,
            com_object=form.com if form.com is not None else summary.com,
            appliance_id=console.appliance_id,
            appliance_T_object=pose,
            extraction_direction=form.extraction_direction,
        )
    except DatabaseUnavailableError:
        raise  # a 503 (server/web/database_errors.py), not the upload's fault
    except StorageError as e:
        raise HTTPException(422, f"component not stored: {e}") from e


async def _with_probed_upload(
    console: ConsoleRuntime,
    pool: Any,
    mesh: UploadFile,
    form: ComponentUpload,
    then: Callable[[StagedMesh, MeshSummary], T],
) -> T:
    """Stage the upload, probe it in the parse pool and run `then(staged, summary)` in a worker
    thread; the staged file is removed afterwards and refusals map to their HTTP answers."""
    try:
        async with pool.admission():
            staged = await stage_upload(
                mesh, console.settings.data_dir / "uploads", console.settings.max_upload_bytes
            )
            try:
                summary = await pool.probe(staged.path, form.units, staged.display_name)
                return await run_in_threadpool(then, staged, summary)
            finally:
                staged.path.unlink(missing_ok=True)
    except MeshParserStalledError as e:  # ParseQueueFullError, UploadRefusedError: the handlers
        raise _busy(f"mesh not parsed: {e}", pool.retry_after_s()) from e
    except MeshProbeError as e:
        raise HTTPException(422, f"mesh refused: {e}") from e
