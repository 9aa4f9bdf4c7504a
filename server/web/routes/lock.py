"""The target lock shared by every console."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from server.console.cell import UnreachableLockError
from server.core.client_identity import current_name
from server.safety.lease import ControlError
from server.storage import NotFoundError
from server.web.deps import ConsoleDep
from server.web.routes.params import IdField
from server.web.routes.serialize import lock_json
from server.web.schemas.records import LockBody

router = APIRouter(prefix="/api/lock", tags=["lock"])


class LockRequest(BaseModel):
    at_id: IdField
    by: str | None = Field(
        None, max_length=64, description="who locks it (default: the X-Atconsole-Client name)"
    )
    confirm_unreachable: bool = Field(
        False, description="lock it even though the arm cannot reach it in the cell"
    )


@router.get("")
def get_lock(console: ConsoleDep) -> LockBody:
    return LockBody.model_validate(lock_json(console.targets.lock_view()))


@router.put("")
def put_lock(request: LockRequest, console: ConsoleDep) -> LockBody:
    """While teleoperation runs, only the holder of control (X-Atconsole-Control) may."""
    by = request.by or current_name()
    try:
        view = console.targets.set_lock(request.at_id, by, request.confirm_unreachable)
        return LockBody.model_validate(lock_json(view))
    except NotFoundError as e:
        raise HTTPException(404, str(e)) from e
    except (UnreachableLockError, ControlError) as e:
        raise HTTPException(409, str(e)) from e


@router.delete("")
def delete_lock(console: ConsoleDep) -> LockBody:
    try:
        return LockBody.model_validate(lock_json(console.targets.set_lock(None, current_name())))
    except ControlError as e:
        raise HTTPException(409, str(e)) from e
