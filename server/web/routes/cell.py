"""The robot cell: its layout, the appliance registration and each AT's reachability in it."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter
from pydantic import BaseModel, Field

from server.web.deps import CellDep, StoreDep
from server.web.routes.params import IdPath
from server.web.schemas.cell import CellBody, ReachabilityBody

router = APIRouter(prefix="/api/cell", tags=["cell"])

Coordinate = Annotated[float, Field(allow_inf_nan=False, ge=-100.0, le=100.0)]
Point = tuple[Coordinate, Coordinate, Coordinate]


class PointPair(BaseModel):
    appliance: Point = Field(description="the feature in the appliance frame (m)")
    world: Point = Field(description="where it was touched in the cell world (m)")


class RegistrationRequest(BaseModel):
    points: list[PointPair] = Field(min_length=3, max_length=100)
    note: str = Field("", max_length=2000)
    confirm: bool = Field(
        False,
        description="store a pose further from the cell file's than the configured bounds "
        "(ATCONSOLE_REGISTRATION_MAX_SHIFT_M, _MAX_TURN_DEG; default 0.2 m, 20 deg)",
    )


@router.get("")
def get_cell(cell: CellDep) -> CellBody:
    return CellBody.model_validate(cell.as_json())


@router.post("/registration", status_code=201)
def post_registration(request: RegistrationRequest, cell: CellDep) -> CellBody:
    """Needs control (X-Atconsole-Control); refused (409) while teleoperation runs, and for a
    pose out of the configured bounds of the cell file's unless `confirm`."""
    cell.register(
        [p.appliance for p in request.points],
        [p.world for p in request.points],
        request.note,
        request.confirm,
    )  # RegistrationError: 422, ConsoleError (not in control, teleoperation running): 409
    return CellBody.model_validate(cell.as_json())


@router.get("/reachability/{at_id}", response_model_exclude_unset=True)
def get_reachability(at_id: IdPath, store: StoreDep, cell: CellDep) -> ReachabilityBody:
    store.get_at(at_id)  # NotFoundError: 404
    result = cell.cell.reachability(at_id)
    if result is None:
        return ReachabilityBody(at_id=at_id, computed=False)
    return ReachabilityBody.model_validate({"at_id": at_id, "computed": True, **result.to_json()})
