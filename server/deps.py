"""Shared resources injected into routes."""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends, Request

from server.console import ConsoleRuntime


def get_console(request: Request) -> ConsoleRuntime:
    return request.app.state.console


ConsoleDep = Annotated[ConsoleRuntime, Depends(get_console)]
