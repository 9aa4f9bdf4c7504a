"""The target lock shared by every console."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, Field

from server.core.client_identity import current_name
from server.web.deps import TargetsDep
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
def get_lock(targets: TargetsDep) -> LockBody:
    return LockBody.model_validate(lock_json(targets.lock_view()))


@router.put("")
def put_lock(request: LockRequest, targets: TargetsDep) -> LockBody:
    """While teleoperation runs, only the holder of control (X-Atconsole-Control) may."""
    by = request.by or current_name()
    # NotFoundError: 404; UnreachableLockError, ControlError: 409
    view = targets.set_lock(request.at_id, by, request.confirm_unreachable)
    return LockBody.model_validate(lock_json(view))


@router.delete("")
def delete_lock(targets: TargetsDep) -> LockBody:
    return LockBody.model_validate(lock_json(targets.set_lock(None, current_name())))
