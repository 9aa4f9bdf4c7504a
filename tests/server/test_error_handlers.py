"""Domain errors raised by routes get their status from the app's handlers, with the message."""

from __future__ import annotations

import pytest
from fastapi import FastAPI
from fastapi.testclient import TestClient

from drivers.errors import DriverConfigError, DriverError
from mapping.registration import RegistrationError
from server.errors import ConsoleError
from server.safety.lease import ControlError
from server.storage import NotFoundError
from server.web import error_handlers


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
    ],
)
def test_domain_errors_answer_with_their_status_and_message(error: Exception, status: int) -> None:
    answer = _client_raising(error).get("/boom")
    assert answer.status_code == status
    assert answer.json() == {"detail": str(error)}


def test_a_real_route_answers_404_for_an_unknown_component(running_app) -> None:
    answer = running_app.client.get("/api/components/987654")
    assert answer.status_code == 404 and "987654" in answer.json()["detail"]
