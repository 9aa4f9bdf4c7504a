"""Control of the console's motion: who holds it, take it, renew its lease, release it.

A client names itself with the `X-Atconsole-Client` header (default "api"); only the holder may
start teleoperation, enable motion, clutch, re-arm, clear faults or calibrate. Anyone may press
the e-stop. `GET /api/control/latch` shows the console's motion latch.
"""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from server.core.client_identity import current_client
from server.safety.lease import DEFAULT_LEASE_S, MAX_LEASE_S, ControlError
from server.web.deps import ConsoleDep

router = APIRouter(prefix="/api/control", tags=["control"])


class ControlRequest(BaseModel):
    """`lease_s`: how long the lease runs without a renewal (at most 2 s)."""

    name: str | None = Field(None, max_length=64)
    lease_s: float = Field(DEFAULT_LEASE_S, gt=0, le=MAX_LEASE_S)


class RenewRequest(BaseModel):
    lease_s: float | None = Field(None, gt=0, le=MAX_LEASE_S)


@router.get("")
def get_control(console: ConsoleDep) -> dict[str, Any]:
    return console.control.as_dict(current_client())


@router.post("")
def take_control(request: ControlRequest, console: ConsoleDep) -> dict[str, Any]:
    client = current_client()
    try:
        console.control.request(client, request.name, request.lease_s)
    except ControlError as e:
        raise HTTPException(409, str(e)) from e
    return console.control.as_dict(client)


@router.post("/renew")
def renew_control(request: RenewRequest, console: ConsoleDep) -> dict[str, Any]:
    client = current_client()
    try:
        console.control.renew(client, request.lease_s)
    except ControlError as e:
        raise HTTPException(409, str(e)) from e
    return console.control.as_dict(client)


@router.delete("")
def release_control(console: ConsoleDep) -> dict[str, Any]:
    client = current_client()
    console.control.release(client)
    return console.control.as_dict(client)


@router.get("/latch")
def get_latch(console: ConsoleDep) -> dict[str, Any]:
    return console.latch.state.as_dict()
