"""Shared fixtures of the server tests: one running console app per test module."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.app import create_app
from server.console import ConsoleRuntime
from server.settings import Settings

# Jobs are waited for by their completion event; this bound only stops a run that hangs, so it
# is far above what a loaded 2-core machine needs (a module's first generation took 40 s idle and
# over 120 s with both cores busy).
JOB_TIMEOUT_S = 900.0
BASE_URL = "http://127.0.0.1:8000"  # a name the console serves (not TestClient's 'testserver')


class RunningApp:
    """A console app under TestClient (lifespan running) that can be restarted on its data dir."""

    def __init__(self, data_dir: Path) -> None:
        self.settings = Settings(
            data_dir=data_dir,
            generation_trials=30,
            generation_candidates=6,
            generation_workers=1,
            max_upload_mb=1,
        )
        self._running = False
        self.client = self._open()

    def _open(self) -> TestClient:
        client = TestClient(create_app(self.settings), base_url=BASE_URL)
        client.__enter__()
        self._running = True
        return client

    @property
    def console(self) -> ConsoleRuntime:
        return self.client.app.state.console

    def wait_idle(self, timeout: float = JOB_TIMEOUT_S) -> None:
        assert self.console.jobs.wait_idle(timeout=timeout), "generation jobs did not finish"

    def restart(self) -> None:
        """Stop the app (lifespan shutdown) and start a new one on the same data dir."""
        self.close()
        self.client = self._open()

    def close(self) -> None:
        if self._running:
            self._running = False
            self.client.__exit__(None, None, None)


@pytest.fixture(scope="session")
def generated_data_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A data dir on which a console ran the shipped components' generation jobs to the end
    (the real pipeline, once per session); the app is closed again."""
    app = RunningApp(tmp_path_factory.mktemp("generated-data"))
    try:
        app.wait_idle()
    finally:
        app.close()
    return app.settings.data_dir


@pytest.fixture(scope="module")
def running_app(
    tmp_path_factory: pytest.TempPathFactory, generated_data_dir: Path
) -> Iterator[RunningApp]:
    """The app on its own copy of `generated_data_dir`: as after the first start's generation
    jobs finished (database, meshes and AT sets), without running them again per module."""
    data_dir = tmp_path_factory.mktemp("atconsole-data")
    shutil.copytree(generated_data_dir, data_dir, dirs_exist_ok=True)
    app = RunningApp(data_dir)
    try:
        app.wait_idle()
        yield app
    finally:
        app.close()
