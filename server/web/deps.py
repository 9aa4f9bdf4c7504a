"""Shared resources injected into routes."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.console.runtime import ConsoleRuntime
from server.uploads.parse_pool import ParsePool


async def get_console(request: Request) -> ConsoleRuntime:
    """Async: resolving it never waits for the thread pool sync routes share (the e-stop's
    route must not, server/web/safety_path.py)."""
    return request.app.state.console


ConsoleDep = Annotated[ConsoleRuntime, Depends(get_console)]


async def get_parse_pool(request: Request) -> ParsePool:
    return request.app.state.parse_pool


ParsePoolDep = Annotated[ParsePool, Depends(get_parse_pool)]
