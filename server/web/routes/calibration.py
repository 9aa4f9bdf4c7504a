"""Finger calibration from the console (the same procedure as `atconsole calibrate fingers`)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from drivers.errors import DriverError
from mapping.finger_calibration import FingerCalibrationError
from server.web.deps import ConsoleDep

router = APIRouter(prefix="/api/calibration/fingers", tags=["calibration"])


class StartRequest(BaseModel):
    actuators: list[str] | None = None
    flex_step: int = Field(250, ge=10, le=3000)
    thumb_step: int = Field(125, ge=10, le=1500)
    samples: int = Field(10, ge=1, le=200)


async def _call(function, *args) -> dict[str, Any]:
    try:
        await run_in_threadpool(function, *args)
    except FingerCalibrationError as e:  # a step that does not fit the session: not now
        raise HTTPException(409, str(e)) from e
    except DriverError as e:
        raise HTTPException(503, f"glove or hand not available: {e}") from e
    return {"ok": True}


@router.get("")
def status(console: ConsoleDep) -> dict[str, Any]:
    return console.finger_calibration.status()


@router.post("/start")
async def start(request: StartRequest, console: ConsoleDep) -> dict[str, Any]:
    service = console.finger_calibration
    await _call(
        service.start, request.actuators, request.flex_step, request.thumb_step, request.samples
    )
    return service.status()


@router.post("/record")
async def record(console: ConsoleDep) -> dict[str, Any]:
    await _call(console.finger_calibration.record)
    return console.finger_calibration.status()


@router.post("/skip")
async def skip(console: ConsoleDep) -> dict[str, Any]:
    await _call(console.finger_calibration.skip)
    return console.finger_calibration.status()


@router.post("/finish")
async def finish(console: ConsoleDep) -> dict[str, Any]:
    await _call(console.finger_calibration.finish)
    return console.finger_calibration.status()


@router.delete("")
def cancel(console: ConsoleDep) -> dict[str, Any]:
    console.finger_calibration.cancel()
    return console.finger_calibration.status()
