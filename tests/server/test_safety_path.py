"""An export flood cannot hold up the e-stop: exports are bounded (one per client, 429 beyond)
and same-origin, and the e-stop runs on its own threads; a served console answers it within
1 s in the middle of 80 concurrent exports."""

from __future__ import annotations

import asyncio
import json
import subprocess
import threading
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.server.served_console import ServedConsole, serve

TOKEN = "safety-path-token-0123456789"
FLOOD = 80


@pytest.fixture(scope="module")
def served(tmp_path_factory: pytest.TempPathFactory) -> Iterator[ServedConsole]:
    console = serve(Path(tmp_path_factory.mktemp("flood")), token=TOKEN)
    try:
        yield console
    finally:
        console.stop()


def test_an_estop_is_answered_within_1_s_during_an_export_flood(served: ServedConsole) -> None:
    statuses: list[int] = []
    flooding = threading.Event()

    async def flood() -> None:
        limits = httpx.Limits(max_connections=FLOOD)
        async with httpx.AsyncClient(headers=served.auth, timeout=120, limits=limits) as client:

            async def export() -> int:
                try:
                    answer = await client.get(f"{served.url}/api/demos/export.zip")
                    return answer.status_code
                except httpx.TransportError:
                    return -1

            tasks = [asyncio.create_task(export()) for _ in range(FLOOD)]
            flooding.set()
            statuses.extend(await asyncio.gather(*tasks))

    flooder = threading.Thread(target=lambda: asyncio.run(flood()), daemon=True)
    flooder.start()
    assert flooding.wait(30)
    # Pressed from another process (curl), as an operator's browser would.
    pressed = subprocess.run(
        ["curl", "-s", "-X", "POST", "-H", f"Authorization: Bearer {TOKEN}",
         "-w", "\n%{http_code} %{time_total}", f"{served.url}/api/teleop/estop"],
        capture_output=True, text=True, timeout=60, check=True,
    ).stdout  # fmt: skip
    flooder.join(timeout=180)
    body, tail = pressed.rsplit("\n", 1)
    code, answered = tail.split()
    assert code == "200" and json.loads(body)["stored"], pressed
    assert float(answered) < 1.0, f"e-stop answered after {answered} s"
    latch = httpx.get(f"{served.url}/api/control/latch", headers=served.auth, timeout=10).json()
    assert latch["estop"]
    assert len(statuses) == FLOOD and -1 not in statuses
    # One export at a time per client: the others were told to come back (an export of no
    # episodes is a quick 409, so a few ran one after the other).
    assert set(statuses) <= {200, 409, 429} and statuses.count(429) >= FLOOD // 2, statuses


def test_exports_need_the_token_and_the_console_origin(served: ServedConsole) -> None:
    url = f"{served.url}/api/demos/export.zip"
    assert httpx.get(url, timeout=10).status_code == 401
    cookie = {"Cookie": f"atconsole_token={TOKEN}"}
    for foreign in (
        {"Origin": "http://evil.example"},
        {"Sec-Fetch-Site": "cross-site"},
        {"Referer": "http://127.0.0.1:9999/page"},
    ):
        assert httpx.get(url, headers={**cookie, **foreign}, timeout=10).status_code == 403
    own = httpx.get(url, headers={**cookie, "Origin": served.url}, timeout=60)
    assert own.status_code != 403
