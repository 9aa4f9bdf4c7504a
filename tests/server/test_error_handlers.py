"""Domain errors raised by routes get their status from the app's handlers, with the message."""

from __future__ import annotations

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from drivers.errors import DriverConfigError, DriverError
from mapping.finger_calibration import FingerCalibrationError
from mapping.registration import RegistrationError
from server.console.trials import NoTargetError
from server.errors import ConsoleError
from server.safety.lease import ControlError
from server.storage import NotFoundError
from server.uploads.parse_pool import ParseQueueFullError
from server.uploads.staging import UploadRefusedError
from server.web import error_handlers
from server.web.export_slots import RETRY_AFTER_S, ExportBusyError


def _client_raising(error: Exception) -> TestClient:
    app = FastAPI()
    error_handlers.install(app)

    @app.get("/boom")
    def boom() -> None:
        raise error

    return TestClient(app, raise_server_exceptions=False)


@pytest.mark.parametrize(
    ("error", "status"),
    [
        (NotFoundError("no component 7"), 404),
        (ConsoleError("stop teleoperation first"), 409),
        (ControlError("console-2 holds control"), 409),
        (RegistrationError("the points are collinear"), 422),
        (DriverError("hand not connected"), 503),
        (DriverConfigError("unknown key"), 503),
        (FingerCalibrationError("calibration is finished; nothing to record"), 409),
        (NoTargetError("no AT is locked"), 409),
        (UploadRefusedError(415, "not a mesh format"), 415),
    ],
)
def test_domain_errors_answer_with_their_status_and_message(error: Exception, status: int) -> None:
    answer = _client_raising(error).get("/boom")
    assert answer.status_code == status
    assert answer.json() == {"detail": str(error)}


@pytest.mark.parametrize(
    ("error", "status", "retry_after"),
    [
        (ParseQueueFullError(7, "the parse queue is full"), 503, "7"),
        (ExportBusyError("2 exports are running"), 429, str(RETRY_AFTER_S)),
    ],
)
def test_busy_errors_say_when_to_retry(error: Exception, status: int, retry_after: str) -> None:
    answer = _client_raising(error).get("/boom")
    assert answer.status_code == status and answer.headers["Retry-After"] == retry_after
    assert answer.json() == {"detail": str(error)}


def test_a_real_route_answers_404_for_an_unknown_component(running_app) -> None:
    answer = running_app.client.get("/api/components/987654")
    assert answer.status_code == 404 and "987654" in answer.json()["detail"]
