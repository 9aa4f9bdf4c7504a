"""503 answers while the database cannot be reached (down, restarting, cut off): every route's
store call raises DatabaseUnavailableError then, answered here with the reason and a
Retry-After, never a 500."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from server.storage import DatabaseUnavailableError

logger = logging.getLogger(__name__)
RETRY_AFTER_S = 5


async def _unavailable(request: Request, exc: Exception) -> JSONResponse:
    logger.warning("%s %s: %s", request.method, request.url.path, exc)
    return JSONResponse(
        status_code=503,
        content={"detail": str(exc)},
        headers={"Retry-After": str(RETRY_AFTER_S)},
    )


def install(app: FastAPI) -> None:
    """Answer DatabaseUnavailableError with 503 and Retry-After."""
    app.add_exception_handler(DatabaseUnavailableError, _unavailable)


__all__ = ["RETRY_AFTER_S", "install"]
