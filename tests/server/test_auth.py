"""The optional token auth boundary in front of pages, API and the viewer websocket."""

from __future__ import annotations

import pytest
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.auth import COOKIE, TokenAuth


def _client() -> TestClient:
    app = FastAPI()

    @app.get("/api/health")
    def health() -> dict[str, str]:
        return {"status": "ok"}

    @app.websocket("/viewer")
    async def viewer(ws: WebSocket) -> None:
        await ws.accept()
        await ws.send_text("hello")
        await ws.close()

    return TestClient(TokenAuth(app, "s3cret"))


def test_requests_without_the_token_are_refused() -> None:
    client = _client()
    response = client.get("/api/health")
    assert response.status_code == 401 and "Bearer" in response.json()["detail"]
    assert client.get("/api/health", headers={"Authorization": "Bearer wrong"}).status_code == 401


def test_bearer_header_and_query_token_then_cookie() -> None:
    client = _client()
    assert client.get("/api/health", headers={"Authorization": "Bearer s3cret"}).status_code == 200
    first = client.get("/api/health?token=s3cret")
    assert first.status_code == 200 and COOKIE in first.headers["set-cookie"]
    assert client.get("/api/health").status_code == 200  # the cookie now carries it


def test_websocket_needs_the_token() -> None:
    client = _client()
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect("/viewer") as ws:
            ws.receive_text()
    with client.websocket_connect("/viewer?token=s3cret") as ws:
        assert ws.receive_text() == "hello"


def test_the_console_app_is_behind_the_token_when_configured(tmp_path) -> None:
    from server.app import create_app
    from server.settings import Settings

    client = TestClient(create_app(Settings(data_dir=tmp_path, auth_token="t0ken")))  # no lifespan
    assert client.get("/api/health").status_code == 401
    assert client.get("/viewer/").status_code == 401
    assert client.get("/upload").status_code == 401
