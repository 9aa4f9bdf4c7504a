"""Components: list, one, and the mesh upload (validated before anything is stored)."""

from __future__ import annotations

import json
import uuid
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, File, Form, HTTPException, UploadFile
from fastapi.concurrency import run_in_threadpool
from pydantic import ValidationError
from scipy.spatial.transform import Rotation

from mapping.frames import se3
from server.deps import ConsoleDep
from server.mesh_probe import MeshProbeError, probe_mesh
from server.mesh_sniff import ACCEPTED_FORMATS, sniff_mesh_format
from server.routes.serialize import at_json, component_json, job_json
from server.storage import NotFoundError
from server.upload_form import ComponentUpload

router = APIRouter(prefix="/api/components", tags=["components"])
SNIFF_BYTES = 4096


@router.get("")
def list_components(console: ConsoleDep) -> list[dict[str, Any]]:
    return [component_json(c) for c in console.store.list_components()]


@router.get("/{component_id}")
def get_component(component_id: int, console: ConsoleDep) -> dict[str, Any]:
    try:
        return component_json(console.store.get_component(component_id))
    except NotFoundError as e:
        raise HTTPException(404, str(e)) from e


@router.get("/{component_id}/ats")
def component_ats(component_id: int, console: ConsoleDep) -> list[dict[str, Any]]:
    """The ATs of the component's latest set, best d_h first."""
    try:
        console.store.get_component(component_id)
    except NotFoundError as e:
        raise HTTPException(404, str(e)) from e
    return [at_json(a) for a in console.store.latest_ats(component_id)]


def _form_error(error: ValidationError) -> str:
    parts = [
        f"{'.'.join(str(p) for p in e['loc']) or 'fields'}: {e['msg']}" for e in error.errors()
    ]
    return "invalid upload fields: " + "; ".join(parts)


@router.post("", status_code=202)
async def upload_component(
    console: ConsoleDep, mesh: Annotated[UploadFile, File()], fields: Annotated[str, Form()]
) -> dict[str, Any]:
    """Upload a mesh with its fields (JSON: name, units, mass, com, position, rpy_deg,
    extraction_direction); on acceptance a generation job starts (202 with its id)."""
    try:
        form = ComponentUpload.model_validate(json.loads(fields))
    except json.JSONDecodeError as e:
        raise HTTPException(422, f"'fields' is not valid JSON: {e}") from e
    except ValidationError as e:
        raise HTTPException(422, _form_error(e)) from e
    data = await mesh.read()  # the body is capped by BodySizeLimit; the file part here
    size = len(data)
    if size == 0:
        raise HTTPException(422, "the mesh file is empty")
    limit = console.settings.max_upload_bytes
    if size > limit:
        raise HTTPException(
            413, f"the mesh file is {size} bytes; at most {limit} bytes are accepted"
        )
    fmt = sniff_mesh_format(data[:SNIFF_BYTES], size)
    if fmt is None:
        raise HTTPException(
            415,
            "unrecognised mesh format (the file name is not trusted); "
            f"accepted: {ACCEPTED_FORMATS}",
        )
    staging = console.settings.data_dir / "uploads"
    staging.mkdir(parents=True, exist_ok=True)
    path = staging / f"{uuid.uuid4().hex}.{fmt}"
    path.write_bytes(data)
    try:
        summary = await run_in_threadpool(
            probe_mesh,
            path,
            form.units,
            console.settings.upload_parse_timeout_s,
            console.settings.upload_parse_memory_mb,
        )
        if form.com is not None and not (
            np.all(np.asarray(form.com) >= np.asarray(summary.bounds_min) - 1e-9)
            and np.all(np.asarray(form.com) <= np.asarray(summary.bounds_max) + 1e-9)
        ):
            raise HTTPException(
                422, "com lies outside the mesh's bounding box (give it in the mesh frame, m)"
            )
        pose = se3(
            Rotation.from_euler("xyz", form.rpy_deg, degrees=True).as_matrix(), form.position
        )
        record = await run_in_threadpool(
            lambda: console.store.add_uploaded_component(
                form.name,
                path,
                form.mass,
                mesh_suffix=f".{fmt}",
                mesh_units=form.units,
                com_object=form.com,
                appliance_id=console.appliance_id,
                appliance_T_object=pose,
                extraction_direction=form.extraction_direction,
            )
        )
    except MeshProbeError as e:
        raise HTTPException(422, f"mesh refused: {e}") from e
    finally:
        path.unlink(missing_ok=True)
    job = console.jobs.submit(record.id)
    await run_in_threadpool(console.component_added, record)
    return {"component": component_json(record), "job_id": job.id, "job": job_json(job)}
