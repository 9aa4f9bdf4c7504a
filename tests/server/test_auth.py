"""The optional token auth boundary in front of pages, API and the viewer websocket."""

from __future__ import annotations

import asyncio

import pytest
from fastapi import FastAPI, WebSocket
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from server.web.auth import COOKIE, TokenAuth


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
    first = client.get("/api/health?token=s3cret&x=1", follow_redirects=False)
    # The token leaves the URL at once: a redirect to the same URL without it sets the cookie.
    assert first.status_code == 303 and first.headers["location"] == "/api/health?x=1"
    assert f"{COOKIE}=s3cret" in first.headers["set-cookie"]
    assert (
        "HttpOnly" in first.headers["set-cookie"]
        and "SameSite=Strict" in first.headers["set-cookie"]
    )
    assert client.get("/api/health").status_code == 200  # the cookie now carries it


def test_token_redirect_stays_on_the_site_and_wrong_tokens_are_refused() -> None:
    sent: list[dict] = []

    async def send(message: dict) -> None:
        sent.append(message)

    async def never_called(*_: object) -> None:
        raise AssertionError("the app must not run: the token check answers itself")

    scope = {
        "type": "http", "method": "GET", "path": "//evil.example/x", "scheme": "http",
        "query_string": b"token=s3cret", "headers": [(b"host", b"127.0.0.1:8000")],
    }  # fmt: skip
    asyncio.run(TokenAuth(never_called, "s3cret")(scope, never_called, send))
    assert sent[0]["status"] == 303
    assert dict(sent[0]["headers"])[b"location"] == b"/evil.example/x"  # not '//evil.example'
    fresh = _client()
    assert fresh.get("/api/health?token=wrong", follow_redirects=False).status_code == 401
    assert fresh.get("/api/health", headers={"Cookie": "atconsole_token=s3cret"}).status_code == 200
    assert fresh.get("/api/health", headers={"Cookie": 'a="\\'}).status_code == 401


def test_websocket_needs_the_token() -> None:
    client = _client()
    with pytest.raises(WebSocketDisconnect):
        with client.websocket_connect("/viewer") as ws:
            ws.receive_text()
    with client.websocket_connect("/viewer?token=s3cret") as ws:
        assert ws.receive_text() == "hello"


def test_the_console_app_is_behind_the_token_when_configured(tmp_path) -> None:
    from server.core.settings import Settings
    from server.web.app import create_app

    client = TestClient(create_app(Settings(data_dir=tmp_path, auth_token="t0ken")))  # no lifespan
    assert client.get("/api/health").status_code == 401
    assert client.get("/viewer/").status_code == 401
    assert client.get("/upload").status_code == 401
