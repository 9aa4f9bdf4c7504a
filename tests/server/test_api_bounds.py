"""No 500s: every id and integer parameter is range-checked at the boundary (the probe's
overflow cases), and a bounded schemathesis run over every operation finds no 5xx."""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import httpx
import pytest
import schemathesis
import uvicorn
from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode

from server.core.settings import Settings
from server.web.app import create_app

if TYPE_CHECKING:
    from tests.server.conftest import RunningApp

BIG = 2**63  # one past SQLite's largest INTEGER
EXAMPLES_PER_OPERATION = 30  # x 28 operations: about 800 requests, well under a minute here

OVERFLOWS = [
    ("PUT", "/api/lock", {"json": {"at_id": BIG}}),
    ("PUT", "/api/lock", {"json": {"at_id": 1e30}}),
    ("PUT", "/api/lock", {"json": {"at_id": 0}}),
    ("POST", "/api/trials", {"json": {"success": True, "at_id": BIG}}),
    ("POST", "/api/trials", {"json": {"success": True, "at_id": 1e30}}),
    ("GET", "/api/jobs/1e23", {}),
    ("GET", f"/api/jobs/{BIG}", {}),
    ("GET", "/api/jobs/-1", {}),
    ("GET", "/api/jobs", {"params": {"limit": "1e30"}}),
    ("GET", "/api/jobs", {"params": {"limit": BIG}}),
    ("GET", "/api/jobs", {"params": {"limit": 0}}),
    ("GET", f"/api/components/{BIG}", {}),
    ("GET", f"/api/components/{BIG}/ats", {}),
    ("GET", "/api/components/1e30/ats", {}),
    ("GET", "/api/trials/rates", {"params": {"component_id": BIG}}),
    ("GET", "/api/trials.csv", {"params": {"component_id": "1e30"}}),
    ("PUT", "/api/lock", {"json": {"at_id": 1, "by": "x" * 65}}),
    ("GET", f"/api/demos/{BIG}", {}),
    ("GET", "/api/demos/0", {}),
    ("GET", "/api/demos", {"params": {"limit": 0}}),
    ("PATCH", f"/api/demos/{BIG}", {"json": {"note": ""}}),
    ("GET", "/api/demos/export.zip", {"params": {"episodes": str(BIG)}}),
    ("GET", "/api/demos/export.zip", {"params": {"episodes": "\u00b2"}}),
]


@pytest.mark.parametrize(
    ("method", "path", "kwargs"), OVERFLOWS, ids=[f"{m} {p} {k}"[:60] for m, p, k in OVERFLOWS]
)
def test_out_of_range_ids_are_422_not_500(
    running_app: RunningApp, method: str, path: str, kwargs: dict
) -> None:
    response = running_app.client.request(method, path, **kwargs)
    assert response.status_code == 422, response.text
    assert "detail" in response.json()


def test_the_largest_id_is_simply_not_found(running_app: RunningApp) -> None:
    largest = BIG - 1
    for path in (f"/api/jobs/{largest}", f"/api/components/{largest}", f"/api/demos/{largest}",
                 f"/api/demos/export.zip?episodes={largest}"):  # fmt: skip
        assert running_app.client.get(path).status_code == 404
    assert running_app.client.put("/api/lock", json={"at_id": largest}).status_code == 404
    response = running_app.client.post("/api/trials", json={"success": True, "at_id": largest})
    assert response.status_code == 404


# --- schemathesis over a real server -----------------------------------------------------------
@pytest.fixture(scope="module")
def fuzzed_url(tmp_path_factory: pytest.TempPathFactory) -> Iterator[str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    data_dir: Path = tmp_path_factory.mktemp("fuzz-data")
    app = create_app(
        Settings(data_dir=data_dir, port=port, generation_trials=30, generation_workers=1,
                 max_upload_mb=1, demo_motion=False)
    )  # fmt: skip
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    deadline = time.monotonic() + 60
    while not server.started:
        assert time.monotonic() < deadline, "the fuzzed server did not start"
        time.sleep(0.05)
    try:
        yield f"http://127.0.0.1:{port}"
    finally:
        try:
            httpx.post(f"http://127.0.0.1:{port}/api/teleop/stop", timeout=10)
        finally:
            server.should_exit = True
            thread.join(timeout=30)


SCHEMA = schemathesis.openapi.from_dict(create_app(Settings(data_dir="unused")).openapi())
OPERATIONS = [result.ok() for result in SCHEMA.get_all_operations()]


def test_every_route_is_fuzzed() -> None:
    assert len(OPERATIONS) >= 28  # the API's operations (pages and the websocket aside)


@pytest.mark.parametrize("operation", OPERATIONS, ids=[o.label for o in OPERATIONS])
def test_no_server_error_for_generated_requests(fuzzed_url: str, operation) -> None:
    strategy = st.one_of(
        operation.as_strategy(GenerationMode.POSITIVE),
        operation.as_strategy(GenerationMode.NEGATIVE),
    )

    @settings(
        max_examples=EXAMPLES_PER_OPERATION,
        derandomize=True,  # the same requests on every run
        database=None,
        deadline=None,
        phases=[Phase.explicit, Phase.generate],
        suppress_health_check=list(HealthCheck),
    )
    @given(case=strategy)
    def no_5xx(case) -> None:
        response = case.call(base_url=fuzzed_url, timeout=60)
        assert response.status_code < 500, (
            f"{case.method} {case.formatted_path} -> {response.status_code}: {response.text[:300]}"
        )

    no_5xx()
