"""Same origin only: the Origin/Host policy, and the console refusing cross-site requests,
cross-site websockets and foreign Host names (DNS rebinding) with 403."""

from __future__ import annotations

from typing import TYPE_CHECKING

import pytest
from starlette.testclient import WebSocketDenialResponse

from server.core.origins import OriginPolicy, host_name, normalize_origin
from server.core.settings import Settings
from tests.server.test_api import box_stl, fields_json

if TYPE_CHECKING:
    from tests.server.conftest import RunningApp

OWN = "http://127.0.0.1:8000"
VIEWER_WS = "ws://127.0.0.1:8000/viewer"
FOREIGN_ORIGINS = [
    pytest.param("http://evil.example", id="other-site"),
    pytest.param("http://127.0.0.1:9999", id="other-port-same-host"),
    pytest.param("https://127.0.0.1:8000", id="other-scheme"),
    pytest.param("null", id="null"),
    pytest.param("not a url", id="malformed"),
]


# --- the policy --------------------------------------------------------------------------------
def test_origins_are_normalised_and_bad_ones_refused() -> None:
    assert normalize_origin("HTTP://Console.Example:80") == "http://console.example"
    assert normalize_origin("https://x.example:8443/") == "https://x.example:8443"
    assert normalize_origin("http://[::1]:8000") == "http://[::1]:8000"
    for bad in ("console.example", "ftp://x", "http://x/path", "http://u@x", "http://x:99999"):
        with pytest.raises(ValueError, match="origin"):
            normalize_origin(bad)
    assert host_name("Example.COM:8000") == "example.com" and host_name("[::1]:80") == "::1"
    with pytest.raises(ValueError, match="allowed_origins"):
        Settings(allowed_origins="https://ok.example, not-an-origin")


def test_policy_decides_by_origin_then_fetch_metadata_then_referer() -> None:
    policy = OriginPolicy({"https://console.lab.example"})
    host = {"host": "127.0.0.1:8000"}
    assert policy.origin_refusal("http", {**host, "origin": OWN}) is None
    assert policy.origin_refusal("ws", {**host, "origin": OWN}) is None
    assert policy.origin_refusal("http", {**host, "origin": "https://console.lab.example"}) is None
    assert "is not this console" in policy.origin_refusal("http", {**host, "origin": "http://e.x"})
    assert "null" in policy.origin_refusal("http", {**host, "origin": "null"})
    assert "same-site" in policy.origin_refusal("http", {**host, "sec-fetch-site": "same-site"})
    assert policy.origin_refusal("http", {**host, "sec-fetch-site": "same-origin"}) is None
    assert "Referer" in policy.origin_refusal("http", {**host, "referer": "http://e.x/page"})
    assert policy.origin_refusal("http", {**host, "referer": f"{OWN}/upload"}) is None
    assert policy.origin_refusal("http", host) is None  # no browser marks: a script


def test_policy_accepts_only_the_console_s_own_host_names() -> None:
    policy = OriginPolicy({"https://console.lab.example"}, listen_host="robot-cell")
    for ok in ("127.0.0.1:8000", "[::1]:8000", "localhost:8000", "10.1.2.3", "robot-cell:8000",
               "console.lab.example", "app.localhost:8000"):  # fmt: skip
        assert policy.host_refusal(ok) is None, ok
    assert "not a name of this console" in policy.host_refusal("evil.example:8000")
    assert policy.host_refusal(None) == "the request has no Host header"


# --- the console ------------------------------------------------------------------------------
@pytest.mark.parametrize("origin", FOREIGN_ORIGINS)
def test_cross_origin_state_changes_are_403_and_change_nothing(
    running_app: RunningApp, origin: str
) -> None:
    client = running_app.client
    before = client.get("/api/components").json()
    stop = client.post("/api/teleop/stop", headers={"Origin": origin})
    assert stop.status_code == 403 and "forbidden" in stop.json()["detail"]
    upload = client.post(
        "/api/components",
        headers={"Origin": origin},
        files={"mesh": ("p.stl", box_stl(), "application/octet-stream")},
        data={"fields": fields_json(name="csrf box")},
    )
    assert upload.status_code == 403
    assert client.put("/api/lock", json={"at_id": 1}, headers={"Origin": origin}).status_code == 403
    assert client.get("/api/components").json() == before  # nothing was created


def test_same_origin_and_scripts_are_served(running_app: RunningApp) -> None:
    client = running_app.client
    assert client.post("/api/teleop/stop", headers={"Origin": OWN}).status_code == 200
    assert client.post("/api/teleop/stop", headers={"Referer": f"{OWN}/upload"}).status_code == 200
    assert client.post("/api/teleop/stop").status_code == 200  # a script without browser marks
    bearer = {"Origin": "http://evil.example", "Authorization": "Bearer anything"}
    assert client.post("/api/teleop/stop", headers=bearer).status_code == 200  # no token set
    assert client.get("/api/health", headers={"Origin": "http://evil.example"}).status_code == 200


def test_a_foreign_host_name_is_refused_even_for_reads(running_app: RunningApp) -> None:
    rebinding = {"Host": "evil.example:8000", "Origin": "http://evil.example:8000"}
    for response in (
        running_app.client.get("/api/components", headers=rebinding),
        running_app.client.post("/api/teleop/stop", headers=rebinding),
    ):
        assert response.status_code == 403
        assert "ATCONSOLE_ALLOWED_ORIGINS" in response.json()["detail"]


@pytest.mark.parametrize("origin", FOREIGN_ORIGINS)
def test_viewer_websocket_refuses_foreign_origins(running_app: RunningApp, origin: str) -> None:
    with pytest.raises(WebSocketDenialResponse) as refused:
        with running_app.client.websocket_connect(VIEWER_WS, headers={"Origin": origin}) as ws:
            ws.receive_bytes()
    assert refused.value.status_code == 403
    assert "Origin" in refused.value.json()["detail"]


def test_viewer_websocket_streams_the_scene_to_its_own_origin(running_app: RunningApp) -> None:
    headers = {"Origin": OWN}
    with running_app.client.websocket_connect(
        VIEWER_WS, headers=headers, subprotocols=[_viser_subprotocol()]
    ) as ws:
        assert len(ws.receive_bytes()) > 0  # scene messages arrive


def _viser_subprotocol() -> str:
    import viser

    return f"viser-v{viser.__version__}"
