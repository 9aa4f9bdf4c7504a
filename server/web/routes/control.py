"""Control of the console's motion: who holds it, take it, renew its lease, release it.

`POST /api/control` answers the new holder's `credential`, once; every holder action (here:
renew, release; elsewhere: start, enable, clutch, re-arm, clear faults, calibrate, register the
cell, change the lock while teleoperation runs) presents it in the `X-Atconsole-Control`
header. `GET /api/control` shows who holds control by name (`X-Atconsole-Client` names a
caller for display, `name` in the request names the holder), never the credential. Anyone may
press the e-stop. `GET /api/control/latch` shows the console's motion latch.
"""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, Field

from server.core.client_identity import current_credential, current_name
from server.safety.lease import DEFAULT_LEASE_S, MAX_LEASE_S
from server.web.deps import ControlDep, LatchDep
from server.web.schemas.control import ControlBody, ControlTaken, LatchBody

router = APIRouter(prefix="/api/control", tags=["control"])


class ControlRequest(BaseModel):
    """`name`: the holder's display name (default: the X-Atconsole-Client name); `lease_s`:
    how long the lease runs without a renewal (at most 2 s)."""

    name: str | None = Field(None, max_length=64)
    lease_s: float = Field(DEFAULT_LEASE_S, gt=0, le=MAX_LEASE_S)


class RenewRequest(BaseModel):
    lease_s: float | None = Field(None, gt=0, le=MAX_LEASE_S)


@router.get("")
def get_control(control: ControlDep) -> ControlBody:
    return ControlBody.model_validate(control.as_dict(current_credential()))


@router.post("")
def take_control(request: ControlRequest, control: ControlDep) -> ControlTaken:
    """Take control (nobody holds it: a new credential) or renew it (the holder's credential
    in X-Atconsole-Control); 409 while another holds it."""
    presented = current_credential()
    name = request.name or current_name()
    # A credential the console did not issue to the holder never becomes one.
    holder = control.request(presented if control.holds(presented) else None, name, request.lease_s)
    return ControlTaken.model_validate(
        {**control.as_dict(holder.credential), "credential": holder.credential}
    )


@router.post("/renew")
def renew_control(request: RenewRequest, control: ControlDep) -> ControlBody:
    credential = current_credential()
    control.renew(credential, request.lease_s)  # ControlError: 409
    return ControlBody.model_validate(control.as_dict(credential))


@router.delete("")
def release_control(control: ControlDep) -> ControlBody:
    credential = current_credential()
    control.release(credential)
    return ControlBody.model_validate(control.as_dict(credential))


@router.get("/latch")
def get_latch(latch: LatchDep) -> LatchBody:
    return LatchBody.model_validate(latch.as_dict())
