"""Shared resources injected into routes: the console's parts, each by its own dependency, so a
route names what it uses (`ConsoleDep`, the whole runtime, only where a route needs several).

Every getter is async: resolving it never waits for the thread pool sync routes share (the
e-stop's route must not, server/web/safety_path.py)."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.calibration.finger_service import FingerCalibrationService
from server.console.cell_view import CellConsoleView
from server.console.runtime import ConsoleRuntime
from server.console.targets import ConsoleTargets
from server.console.trials import ConsoleTrials
from server.core.settings import Settings
from server.demos.service import DemoService
from server.safety.latch import MotionLatch
from server.safety.lease import ControlLease
from server.storage import Store
from server.teleop.service import TeleopService
from server.uploads.parse_pool import ParsePool


async def get_console(request: Request) -> ConsoleRuntime:
    return request.app.state.console


ConsoleDep = Annotated[ConsoleRuntime, Depends(get_console)]


async def get_settings(request: Request) -> Settings:
    return request.app.state.console.settings


async def get_store(request: Request) -> Store:
    return request.app.state.console.store


async def get_teleop(request: Request) -> TeleopService:
    return request.app.state.console.teleop


async def get_control(request: Request) -> ControlLease:
    return request.app.state.console.control


async def get_latch(request: Request) -> MotionLatch:
    return request.app.state.console.latch


async def get_cell(request: Request) -> CellConsoleView:
    return request.app.state.console.cell_view


async def get_targets(request: Request) -> ConsoleTargets:
    return request.app.state.console.targets


async def get_trials(request: Request) -> ConsoleTrials:
    return request.app.state.console.trials


async def get_demos(request: Request) -> DemoService:
    return request.app.state.console.demos


async def get_calibration(request: Request) -> FingerCalibrationService:
    return request.app.state.console.finger_calibration


async def get_parse_pool(request: Request) -> ParsePool:
    return request.app.state.parse_pool


SettingsDep = Annotated[Settings, Depends(get_settings)]
StoreDep = Annotated[Store, Depends(get_store)]
"""The database: components, AT sets, jobs, trials."""
TeleopDep = Annotated[TeleopService, Depends(get_teleop)]
ControlDep = Annotated[ControlLease, Depends(get_control)]
"""Who holds control of the console's motion."""
LatchDep = Annotated[MotionLatch, Depends(get_latch)]
"""The motion latch (e-stop, faults)."""
CellDep = Annotated[CellConsoleView, Depends(get_cell)]
"""The cell: its layout, registration and reachability (`.cell`)."""
TargetsDep = Annotated[ConsoleTargets, Depends(get_targets)]
"""The target lock shared by every console."""
TrialsDep = Annotated[ConsoleTrials, Depends(get_trials)]
DemosDep = Annotated[DemoService, Depends(get_demos)]
CalibrationDep = Annotated[FingerCalibrationService, Depends(get_calibration)]
"""The finger calibration service."""
ParsePoolDep = Annotated[ParsePool, Depends(get_parse_pool)]
