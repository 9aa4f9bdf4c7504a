"""The console as `atconsole serve` runs it (a uvicorn subprocess, real sockets): no secret in
its logs, the viewer websocket checks Origin, concurrent uploads queue instead of failing."""

from __future__ import annotations

import re
import secrets
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
import viser
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from server.core.log_redaction import REDACTED
from tests.server.served_console import ServedConsole, serve
from tests.server.test_api import box_stl, fields_json

SUBPROTOCOL = f"viser-v{viser.__version__}"
CONCURRENT_UPLOADS = 15
PAGE_LATENCY_LIMIT_S = 2.0


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServedConsole]:
    console = serve(
        tmp_path_factory.mktemp("served"),
        token=f"tok-{secrets.token_hex(12)}",
        generation_trials="200",
        generation_workers="2",
    )
    try:
        yield console
    finally:
        console.stop()


def _viewer(console: ServedConsole, origin: str, cookie: bool = True, query: str = ""):
    headers = {"Cookie": f"atconsole_token={console.token}"} if cookie else None
    return connect(
        f"ws://127.0.0.1:{console.port}/viewer{query}",
        origin=origin,
        additional_headers=headers,
        subprotocols=[SUBPROTOCOL],
        open_timeout=10,
    )


def test_a_token_session_leaves_no_token_in_the_logs(served: ServedConsole) -> None:
    with httpx.Client(base_url=served.url, timeout=10, follow_redirects=True) as browser:
        page = browser.get(f"/?token={served.token}")  # the link an operator is given
        assert page.status_code == 200 and "<script" in page.text
        assert [r.status_code for r in page.history] == [303, 307]  # token stripped, then /viewer/
        assert served.token not in str(page.url)
        assert browser.get(f"/upload?token={served.token}").status_code == 200
        assert browser.get("/api/health?token=wrong-token").status_code == 401
    with _viewer(served, served.url, cookie=False, query=f"?token={served.token}") as ws:
        assert ws.recv(timeout=10)
    time.sleep(0.5)  # the access log line of the last request
    log = served.log()
    assert served.token not in log
    assert f"/?token={REDACTED}" in log and f"/viewer?token={REDACTED}" in log
    assert "wrong-token" not in log


def test_the_start_up_output_names_the_console_url_and_no_other_port(
    served: ServedConsole,
) -> None:
    log = served.log()
    (ready,) = [line for line in log.splitlines() if "console ready at" in line]
    assert ready.endswith(f"console ready at http://127.0.0.1:{served.port}/")
    start_up = log[: log.index("Uvicorn running on")]
    ports = set(re.findall(r"(?:127\.0\.0\.1|localhost):(\d+)", start_up))
    assert ports == {str(served.port)}, ports  # viser's internal port is not shown


@pytest.mark.parametrize(
    "origin", ["http://evil.example", "http://127.0.0.1:9999", "null", "http://localhost:1"]
)
def test_viewer_websocket_with_the_cookie_refuses_other_origins(
    served: ServedConsole, origin: str
) -> None:
    with pytest.raises(InvalidStatus) as refused:
        with _viewer(served, origin) as ws:
            ws.recv(timeout=5)
    assert refused.value.response.status_code == 403
    assert "refused WEBSOCKET /viewer" in served.log()


def test_viewer_websocket_streams_the_scene_to_the_console_s_own_pages(
    served: ServedConsole,
) -> None:
    with _viewer(served, served.url) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        assert len(ws.recv(timeout=10)) > 0


def test_head_answers_like_get(served: ServedConsole) -> None:
    for path in ("/", "/viewer/", "/upload", "/api/health"):
        get = httpx.get(served.url + path, headers=served.auth)
        head = httpx.head(served.url + path, headers=served.auth)
        assert head.status_code == get.status_code and head.content == b""
        same = {k: v for k, v in get.headers.items() if k != "date"}
        assert {k: v for k, v in head.headers.items() if k != "date"} == same, path
    assert httpx.head(served.url + "/viewer/", headers=served.auth).status_code == 200


def test_concurrent_valid_uploads_all_queue_and_pages_stay_responsive(
    served: ServedConsole,
) -> None:
    statuses: list[int] = []
    details: list[str] = []
    latencies: list[float] = []
    done = threading.Event()

    def upload(index: int) -> None:
        response = httpx.post(
            f"{served.url}/api/components",
            headers=served.auth,
            files={"mesh": ("part.stl", box_stl(), "application/octet-stream")},
            data={"fields": fields_json(name=f"load box {index}")},
            timeout=120,
        )
        statuses.append(response.status_code)
        details.append(response.text[:200])

    def watch_pages() -> None:
        while not done.is_set():
            started = time.monotonic()
            httpx.get(f"{served.url}/", headers=served.auth, timeout=10)
            latencies.append(time.monotonic() - started)
            time.sleep(0.1)

    watcher = threading.Thread(target=watch_pages)
    uploads = [threading.Thread(target=upload, args=(i,)) for i in range(CONCURRENT_UPLOADS)]
    watcher.start()
    for thread in uploads:
        thread.start()
    for thread in uploads:
        thread.join(180)
    done.set()
    watcher.join(20)
    assert statuses == [202] * CONCURRENT_UPLOADS, details
    assert latencies and max(latencies) < PAGE_LATENCY_LIMIT_S, max(latencies)


def test_a_full_parse_queue_is_503_with_retry_after(tmp_path: Path) -> None:
    console = serve(
        tmp_path, generation_trials="30", upload_parse_workers="1", upload_parse_queue="0"
    )
    try:
        responses: list[httpx.Response] = []

        def upload(index: int) -> None:
            responses.append(
                httpx.post(
                    f"{console.url}/api/components",
                    files={"mesh": ("part.stl", box_stl(), "application/octet-stream")},
                    data={"fields": fields_json(name=f"queued box {index}")},
                    timeout=120,
                )
            )

        threads = [threading.Thread(target=upload, args=(i,)) for i in range(6)]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(120)
        statuses = sorted(r.status_code for r in responses)
        assert set(statuses) <= {202, 503} and 202 in statuses and 503 in statuses, statuses
        for busy in (r for r in responses if r.status_code == 503):
            assert int(busy.headers["retry-after"]) >= 1
            detail = busy.json()["detail"]
            assert re.search(r"parsing \d+ uploads already .* retry in \d+ s", detail), detail
    finally:
        console.stop()
