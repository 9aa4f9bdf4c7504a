"""Finger calibration from the console (the same procedure as `atconsole calibrate fingers`)."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from fastapi.concurrency import run_in_threadpool
from pydantic import BaseModel, Field

from drivers.errors import DriverError
from server.web.deps import CalibrationDep
from server.web.schemas.base import OkBody
from server.web.schemas.calibration import FingerCalibrationStatus

router = APIRouter(prefix="/api/calibration/fingers", tags=["calibration"])


class StartRequest(BaseModel):
    actuators: list[str] | None = None
    flex_step: int = Field(250, ge=10, le=3000)
    thumb_step: int = Field(125, ge=10, le=1500)
    samples: int = Field(10, ge=1, le=200)


async def _call(function, *args) -> OkBody:
    try:  # a step that does not fit the session: 409 (server/web/error_handlers.py)
        await run_in_threadpool(function, *args)
    except DriverError as e:  # the handlers' 503, with the devices named
        raise HTTPException(503, f"glove or hand not available: {e}") from e
    return OkBody(ok=True)


@router.get("", response_model_exclude_unset=True)
def status(service: CalibrationDep) -> FingerCalibrationStatus:
    return FingerCalibrationStatus.model_validate(service.status())


@router.post("/start", response_model_exclude_unset=True)
async def start(request: StartRequest, service: CalibrationDep) -> FingerCalibrationStatus:
    await _call(
        service.start, request.actuators, request.flex_step, request.thumb_step, request.samples
    )
    return FingerCalibrationStatus.model_validate(service.status())


@router.post("/record", response_model_exclude_unset=True)
async def record(service: CalibrationDep) -> FingerCalibrationStatus:
    await _call(service.record)
    return FingerCalibrationStatus.model_validate(service.status())


@router.post("/skip", response_model_exclude_unset=True)
async def skip(service: CalibrationDep) -> FingerCalibrationStatus:
    await _call(service.skip)
    return FingerCalibrationStatus.model_validate(service.status())


@router.post("/finish", response_model_exclude_unset=True)
async def finish(service: CalibrationDep) -> FingerCalibrationStatus:
    await _call(service.finish)
    return FingerCalibrationStatus.model_validate(service.status())


@router.delete("", response_model_exclude_unset=True)
def cancel(service: CalibrationDep) -> FingerCalibrationStatus:
    service.cancel()
    return FingerCalibrationStatus.model_validate(service.status())
