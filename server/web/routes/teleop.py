"""Teleoperation: start/stop, the operator's switches, and the loop's state and latency."""

from __future__ import annotations

from collections.abc import Callable

from fastapi import APIRouter
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from server.web.deps import LatchDep, TeleopDep
from server.web.safety_path import on_safety_path
from server.web.schemas.base import OkBody
from server.web.schemas.teleop import DeadmanBody, EstopBody, TeleopStatusBody

router = APIRouter(prefix="/api/teleop", tags=["teleoperation"])


class DeadmanRequest(BaseModel):
    """`held` true with `lease_s`: held for that long unless renewed (a client holding a button
    renews it); without `lease_s`: held until released (a wired enabling switch's bridge)."""

    held: bool
    lease_s: float | None = Field(None, gt=0, le=5.0)


class ClutchRequest(BaseModel):
    engaged: bool


def _done(call: Callable[[], object]) -> OkBody:
    """`call()` (a TeleopError, refused now, answers 409: server/web/error_handlers.py)."""
    call()
    return OkBody(ok=True)


@router.get("", response_model_exclude_unset=True)
def get_status(teleop: TeleopDep) -> TeleopStatusBody:
    return TeleopStatusBody.model_validate(teleop.status())


@router.post("/start", response_model_exclude_unset=True)
def start(teleop: TeleopDep) -> TeleopStatusBody:
    _done(teleop.start)
    return TeleopStatusBody.model_validate(teleop.status())


@router.post("/stop", response_model_exclude_unset=True)
async def stop(teleop: TeleopDep) -> TeleopStatusBody:
    """On the safety path (server/web/safety_path.py): no other request can hold it up."""
    await on_safety_path(teleop.stop)
    return TeleopStatusBody.model_validate(await on_safety_path(teleop.status))


@router.post("/estop")
async def estop(teleop: TeleopDep, latch: LatchDep) -> EstopBody:
    """Latched at once, always, on the safety path; `stored` false (and `persist_error`) if
    the data directory could not store it (every console shows it; re-arm and start are
    refused meanwhile)."""
    await on_safety_path(teleop.press_estop)
    error = latch.persist_error
    return EstopBody(ok=True, stored=error is None, persist_error=error)


@router.post("/rearm")
def rearm(teleop: TeleopDep) -> OkBody:
    return _done(teleop.rearm)


@router.post("/clear-fault")
def clear_fault(teleop: TeleopDep) -> OkBody:
    return _done(teleop.clear_fault)


@router.post("/deadman")
async def deadman(request: DeadmanRequest, teleop: TeleopDep) -> DeadmanBody:
    """`motion_enabled`: the console's own state after the request (running, not latched,
    held); a press is 409 without control, while stopped or latched. A release runs on the
    safety path, a press in the shared pool."""
    call = lambda: teleop.set_deadman(request.held, request.lease_s)  # noqa: E731
    enabled = await (on_safety_path(call) if not request.held else run_in_threadpool(call))
    return DeadmanBody(ok=True, motion_enabled=enabled)


@router.post("/clutch")
def clutch(request: ClutchRequest, teleop: TeleopDep) -> OkBody:
    return _done(lambda: teleop.set_clutch(request.engaged))
