"""A real console server (uvicorn in a thread) and Debian's headless Chromium, run by Playwright."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import httpx
import pytest
import uvicorn

from server.cli.serve import WS_PING_INTERVAL_S, WS_PING_TIMEOUT_S
from server.console.runtime import ConsoleRuntime
from server.core.settings import Settings
from server.web.app import create_app
from tests.server.conftest import JOB_TIMEOUT_S
from tests.support.chromium import CHROMIUM, CHROMIUM_ARGS
from tests.support.ports import free_port
from tests.support.store_samples import seed_default_cell_ats


@dataclass
class RunningConsole:
    url: str
    console: ConsoleRuntime
    http: httpx.Client


@pytest.fixture(scope="package")
def running_console(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningConsole]:
    data_dir: Path = tmp_path_factory.mktemp("console-data")
    seed_default_cell_ats(data_dir)
    port = free_port()
    # Uploads in these tests generate with few trials.
    settings = Settings(
        data_dir=data_dir,
        port=port,
        generation_trials=300,
        generation_candidates=12,
        generation_preview_trials=0,
        generation_workers=1,
    )
    app = create_app(settings)
    config = uvicorn.Config(
        app,
        host="127.0.0.1",
        port=port,
        log_level="warning",
        ws_ping_interval=WS_PING_INTERVAL_S,
        ws_ping_timeout=WS_PING_TIMEOUT_S,
    )  # as `atconsole serve`
    server = uvicorn.Server(config)
    thread = threading.Thread(target=server.run, daemon=True)
    thread.start()
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while not server.started:
        assert time.monotonic() < deadline, "console server did not start"
        time.sleep(0.05)
    console: ConsoleRuntime = app.state.console
    assert console.jobs.wait_idle(timeout=JOB_TIMEOUT_S), "initial generation did not finish"
    with httpx.Client(base_url=url, timeout=10) as http:
        yield RunningConsole(url, console, http)
    server.should_exit = True
    thread.join(timeout=15)


@pytest.fixture(scope="package")
def browser() -> Iterator[object]:
    if not Path(CHROMIUM).exists():
        pytest.fail(f"Chromium not found at {CHROMIUM}: run scripts/install --dev")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        instance = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield instance
        instance.close()


@pytest.fixture(autouse=True)
def _shared_console_left_safe(request: pytest.FixtureRequest) -> Iterator[None]:
    """A test that fails half-way (the e-stop pressed, not re-armed) must not make every later
    test on the package's one console fail on its latch: after each test, teleoperation is
    stopped and a latch it left is released (the failing test has already failed)."""
    yield
    if "running_console" not in request.fixturenames:
        return
    console: ConsoleRuntime = request.getfixturevalue("running_console").console
    if console.latch.state.engaged:
        console.teleop.stop()
        if console.latch.state.estop:
            console.latch.rearm(deadman_held=False)
        if console.latch.state.fault is not None:
            console.latch.clear_fault(deadman_held=False)
