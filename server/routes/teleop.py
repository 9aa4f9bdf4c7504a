"""Teleoperation: start/stop, the operator's switches, and the loop's state and latency."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from server.deps import ConsoleDep
from server.teleop.service import TeleopError

router = APIRouter(prefix="/api/teleop", tags=["teleoperation"])


class DeadmanRequest(BaseModel):
    """`held` true with `lease_s`: held for that long unless renewed (a client holding a button
    renews it); without `lease_s`: held until released (a wired enabling switch's bridge)."""

    held: bool
    lease_s: float | None = Field(None, gt=0, le=5.0)


class ClutchRequest(BaseModel):
    engaged: bool


def _conflict(call) -> dict[str, Any]:
    try:
        call()
    except TeleopError as e:
        raise HTTPException(409, str(e)) from e
    return {"ok": True}


@router.get("")
def get_status(console: ConsoleDep) -> dict[str, Any]:
    return console.teleop.status()


@router.post("/start")
def start(console: ConsoleDep) -> dict[str, Any]:
    _conflict(console.teleop.start)
    return console.teleop.status()


@router.post("/stop")
def stop(console: ConsoleDep) -> dict[str, Any]:
    console.teleop.stop()
    return console.teleop.status()


@router.post("/estop")
def estop(console: ConsoleDep) -> dict[str, Any]:
    """Latched at once, always; `stored` false (and `persist_error`) if the data directory
    could not store it (every console shows it; re-arm and start are refused meanwhile)."""
    console.teleop.press_estop()
    error = console.latch.persist_error
    return {"ok": True, "stored": error is None, "persist_error": error}


@router.post("/rearm")
def rearm(console: ConsoleDep) -> dict[str, Any]:
    return _conflict(console.teleop.rearm)


@router.post("/clear-fault")
def clear_fault(console: ConsoleDep) -> dict[str, Any]:
    return _conflict(console.teleop.clear_fault)


@router.post("/deadman")
def deadman(request: DeadmanRequest, console: ConsoleDep) -> dict[str, Any]:
    """`motion_enabled`: the console's own state after the request (running, not latched,
    held); a press is 409 without control, while stopped or latched."""
    try:
        enabled = console.teleop.set_deadman(request.held, request.lease_s)
    except TeleopError as e:
        raise HTTPException(409, str(e)) from e
    return {"ok": True, "motion_enabled": enabled}


@router.post("/clutch")
def clutch(request: ClutchRequest, console: ConsoleDep) -> dict[str, Any]:
    return _conflict(lambda: console.teleop.set_clutch(request.engaged))
