"""The domain errors' HTTP answers, in one place: a route raises the service's own error and the
app turns it into a status and a JSON `detail` (the error's message), so no route maps errors
by hand.

| error | status |
|---|---|
| NotFoundError (an unknown id) | 404 |
| ConsoleError (not possible now: control, latch, a session in progress) | 409 |
| MappingError (points, tables or poses that cannot be used) | 422 |
| DriverError (a device that does not answer) | 503 |

Starlette picks the handler of the nearest class in the error's MRO, so a NotFoundError is a
404 although it is also a StorageError.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from drivers.errors import DriverError
from mapping.errors import MappingError
from server.errors import ConsoleError
from server.storage import NotFoundError

ERROR_STATUS: tuple[tuple[type[Exception], int], ...] = (
    (NotFoundError, 404),
    (ConsoleError, 409),
    (MappingError, 422),
    (DriverError, 503),
)


def _answer(status: int) -> Callable[[Request, Exception], Awaitable[JSONResponse]]:
    async def handler(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse(status_code=status, content={"detail": str(exc)})

    return handler


def install(app: FastAPI) -> None:
    """Register the answers of ERROR_STATUS on `app`."""
    for error, status in ERROR_STATUS:
        app.add_exception_handler(error, _answer(status))


__all__ = ["ERROR_STATUS", "install"]
