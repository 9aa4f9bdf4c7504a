"""Finger calibration from the console (the same procedure as `atconsole calibrate fingers`)."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from drivers.errors import DriverError
from mapping.finger_calibration import FingerCalibrationError
from server.web.deps import ConsoleDep
from server.web.schemas.base import OkBody
from server.web.schemas.calibration import FingerCalibrationStatus

router = APIRouter(prefix="/api/calibration/fingers", tags=["calibration"])


class StartRequest(BaseModel):
    actuators: list[str] | None = None
    flex_step: int = Field(250, ge=10, le=3000)
    thumb_step: int = Field(125, ge=10, le=1500)
    samples: int = Field(10, ge=1, le=200)


async def _call(function, *args) -> OkBody:
    try:
        await run_in_threadpool(function, *args)
    except FingerCalibrationError as e:  # a step that does not fit the session: not now
        raise HTTPException(409, str(e)) from e
    except DriverError as e:
        raise HTTPException(503, f"glove or hand not available: {e}") from e
    return OkBody(ok=True)


@router.get("", response_model_exclude_unset=True)
def status(console: ConsoleDep) -> FingerCalibrationStatus:
    return FingerCalibrationStatus.model_validate(console.finger_calibration.status())


@router.post("/start", response_model_exclude_unset=True)
async def start(request: StartRequest, console: ConsoleDep) -> FingerCalibrationStatus:
    service = console.finger_calibration
    await _call(
        service.start, request.actuators, request.flex_step, request.thumb_step, request.samples
    )
    return FingerCalibrationStatus.model_validate(service.status())


@router.post("/record", response_model_exclude_unset=True)
async def record(console: ConsoleDep) -> FingerCalibrationStatus:
    await _call(console.finger_calibration.record)
    return FingerCalibrationStatus.model_validate(console.finger_calibration.status())


@router.post("/skip", response_model_exclude_unset=True)
async def skip(console: ConsoleDep) -> FingerCalibrationStatus:
    await _call(console.finger_calibration.skip)
    return FingerCalibrationStatus.model_validate(console.finger_calibration.status())


@router.post("/finish", response_model_exclude_unset=True)
async def finish(console: ConsoleDep) -> FingerCalibrationStatus:
    await _call(console.finger_calibration.finish)
    return FingerCalibrationStatus.model_validate(console.finger_calibration.status())


@router.delete("", response_model_exclude_unset=True)
def cancel(console: ConsoleDep) -> FingerCalibrationStatus:
    console.finger_calibration.cancel()
    return FingerCalibrationStatus.model_validate(console.finger_calibration.status())
