"""Recorded demonstrations: the episode list, an episode's note, the LeRobotDataset download."""

from __future__ import annotations

import shutil
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query, Request
from fastapi.responses import FileResponse
from pydantic import BaseModel, Field
from starlette.background import BackgroundTask

from server.demos.errors import DemoError
from server.demos.export_request import export_zip, parse_episode_ids
from server.storage.episode_store import EpisodeRecord
from server.web.deps import DemosDep, SettingsDep
from server.web.export_slots import ExportSlots
from server.web.routes.params import BeforeQuery, IdPath, LimitQuery, next_before
from server.web.schemas.demos import EpisodeBody, EpisodePage

router = APIRouter(prefix="/api/demos", tags=["demonstrations"])


def episode_json(record: EpisodeRecord) -> EpisodeBody:
    return EpisodeBody(
        id=record.id,
        operator=record.operator,
        at_id=record.at_id,
        at_key=record.at_key,
        component=record.component,
        trial_id=record.trial_id,
        outcome=record.outcome,
        note=record.note,
        samples=record.samples,
        frames=record.frames,
        duration_s=record.duration_s,
        counts=record.counts,
        complete=record.complete,
        recording=record.open,
        started_at=record.started_at.isoformat(),
        ended_at=record.ended_at.isoformat() if record.ended_at else None,
    )


class NoteRequest(BaseModel):
    note: str = Field(..., max_length=2000)


@router.get("")
def list_episodes(
    demos: DemosDep, limit: LimitQuery = 100, before: BeforeQuery = None
) -> EpisodePage:
    """Episodes, newest first, a page at a time (`next_before`: the next page's `before`)."""
    records = demos.episodes.list_episodes(limit, before)
    return EpisodePage(
        episodes=[episode_json(r) for r in records],
        next_before=next_before([r.id for r in records], limit),
    )


_EXPORTS = ExportSlots()


EXPORT_RESPONSES: dict[int | str, dict[str, Any]] = {
    200: {
        "description": "the zipped LeRobotDataset v3.0 folder (lerobot_dataset.zip)",
        "content": {"application/zip": {"schema": {"type": "string", "format": "binary"}}},
    },
    429: {
        "description": "an export of this client's (or two in all) runs: retry after "
        "`Retry-After` seconds"
    },
}


@router.get("/export.zip", response_class=FileResponse, responses=EXPORT_RESPONSES)
def export_lerobot_zip(
    demos: DemosDep,
    settings: SettingsDep,
    request: Request,
    episodes: Annotated[
        str | None, Query(max_length=2000, description="ids, comma-separated (default: all)")
    ] = None,
) -> FileResponse:
    """The episodes as a zipped LeRobotDataset v3.0 folder; one export at a time per client
    (and two in all): 429 with Retry-After beyond."""
    try:
        ids = parse_episode_ids(episodes)
    except DemoError as e:
        raise HTTPException(422, str(e)) from e
    client = request.client.host if request.client is not None else "unknown"
    # ExportBusyError: 429 with Retry-After, NotFoundError: 404, DemoError: 409
    with _EXPORTS.slot(client):
        path = export_zip(demos.episodes, demos.data_dir, ids, settings.demo_fps)
    return FileResponse(
        path,
        media_type="application/zip",
        filename="lerobot_dataset.zip",
        background=BackgroundTask(shutil.rmtree, path.parent, ignore_errors=True),
    )


@router.get("/{episode_id}")
def get_episode(episode_id: IdPath, demos: DemosDep) -> EpisodeBody:
    return episode_json(demos.episodes.get_episode(episode_id))


@router.patch("/{episode_id}")
def set_note(episode_id: IdPath, request: NoteRequest, demos: DemosDep) -> EpisodeBody:
    """The operator's note on an episode."""
    return episode_json(demos.episodes.set_note(episode_id, request.note))
