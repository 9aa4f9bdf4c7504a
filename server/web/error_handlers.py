"""The domain errors' HTTP answers, in one place: a route raises the service's own error and the
app turns it into a status and a JSON `detail` (the error's message), so no route maps errors
by hand.

| error | status |
|---|---|
| NotFoundError (an unknown id) | 404 |
| ConsoleError (not possible now: control, latch, a session in progress) | 409 |
| MappingError (points, tables or poses that cannot be used) | 422 |
| DriverError (a device that does not answer) | 503 |
| FingerCalibrationError (a calibration step that does not fit the session now) | 409 |
| UploadRefusedError (an upload's file refused) | its `status` (413, 415...) |
| ParseQueueFullError (the mesh parse queue is full) | 503 with Retry-After |
| ExportBusyError (an export of the client's, or too many, running) | 429 with Retry-After |

Starlette picks the handler of the nearest class in the error's MRO, so a NotFoundError is a
404 although it is also a StorageError.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse

from drivers.errors import DriverError
from mapping.errors import MappingError
from mapping.finger_calibration import FingerCalibrationError
from server.errors import ConsoleError
from server.storage import NotFoundError
from server.uploads.parse_pool import ParseQueueFullError
from server.uploads.staging import UploadRefusedError
from server.web.export_slots import RETRY_AFTER_S, ExportBusyError

ERROR_STATUS: tuple[tuple[type[Exception], int], ...] = (
    (NotFoundError, 404),
    (ConsoleError, 409),
    (MappingError, 422),
    (DriverError, 503),
    (FingerCalibrationError, 409),  # a MappingError, but the session's state, not the input
)


def _answer(status: int) -> Callable[[Request, Exception], Awaitable[JSONResponse]]:
    async def handler(_: Request, exc: Exception) -> JSONResponse:
        return JSONResponse(status_code=status, content={"detail": str(exc)})

    return handler


def _detail(status: int, exc: Exception, retry_after_s: int | None = None) -> JSONResponse:
    headers = None if retry_after_s is None else {"Retry-After": str(retry_after_s)}
    return JSONResponse(status_code=status, content={"detail": str(exc)}, headers=headers)


async def _upload_refused(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, UploadRefusedError)
    return _detail(exc.status, exc)


async def _parse_queue_full(_: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, ParseQueueFullError)
    return _detail(503, exc, exc.retry_after_s)


async def _export_busy(_: Request, exc: Exception) -> JSONResponse:
    return _detail(429, exc, RETRY_AFTER_S)


def install(app: FastAPI) -> None:
    """Register the answers of ERROR_STATUS and of the errors that carry their status or
    Retry-After on `app`."""
    for error, status in ERROR_STATUS:
        app.add_exception_handler(error, _answer(status))
    app.add_exception_handler(UploadRefusedError, _upload_refused)
    app.add_exception_handler(ParseQueueFullError, _parse_queue_full)
    app.add_exception_handler(ExportBusyError, _export_busy)


__all__ = ["ERROR_STATUS", "install"]
