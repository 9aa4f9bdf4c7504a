"""The robot cell: its layout, the appliance registration and each AT's reachability in it."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from mapping.registration import RegistrationError
from server.errors import ConsoleError
from server.storage import NotFoundError
from server.web.deps import ConsoleDep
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
def get_cell(console: ConsoleDep) -> CellBody:
    return CellBody.model_validate(console.cell_json())


@router.post("/registration", status_code=201)
def post_registration(request: RegistrationRequest, console: ConsoleDep) -> CellBody:
    """Needs control (X-Atconsole-Control); refused (409) while teleoperation runs, and for a
    pose out of the configured bounds of the cell file's unless `confirm`."""
    try:
        console.register_appliance(
            [p.appliance for p in request.points],
            [p.world for p in request.points],
            request.note,
            request.confirm,
        )
    except RegistrationError as e:
        raise HTTPException(422, str(e)) from e
    except ConsoleError as e:  # not in control, teleoperation running
        raise HTTPException(409, str(e)) from e
    return CellBody.model_validate(console.cell_json())


@router.get("/reachability/{at_id}", response_model_exclude_unset=True)
def get_reachability(at_id: IdPath, console: ConsoleDep) -> ReachabilityBody:
    try:
        console.store.get_at(at_id)
    except NotFoundError as e:
        raise HTTPException(404, str(e)) from e
    result = console.cell_state.reachability(at_id)
    if result is None:
        return ReachabilityBody(at_id=at_id, computed=False)
    return ReachabilityBody.model_validate({"at_id": at_id, "computed": True, **result.to_json()})
