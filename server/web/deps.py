"""Shared resources injected into routes."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.console.runtime import ConsoleRuntime
from server.uploads.parse_pool import ParsePool


def get_console(request: Request) -> ConsoleRuntime:
    return request.app.state.console


ConsoleDep = Annotated[ConsoleRuntime, Depends(get_console)]


def get_parse_pool(request: Request) -> ParsePool:
    return request.app.state.parse_pool


ParsePoolDep = Annotated[ParsePool, Depends(get_parse_pool)]
