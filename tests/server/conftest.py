"""Shared fixtures of the server tests: one running console app per test module."""

from __future__ import annotations

import shutil
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from server.console.runtime import ConsoleRuntime
from server.core.settings import Settings
from server.web.app import create_app
from tests.support.database import Databases
from tests.support.store_samples import sample_at_set, seed_store

# Jobs are waited for by their completion event; this bound only stops a run that hangs, so it
# is far above what a loaded 2-core machine needs (a module's first generation took 40 s idle and
# over 120 s with both cores busy).
JOB_TIMEOUT_S = 900.0
BASE_URL = "http://127.0.0.1:8000"  # a name the console serves (not TestClient's 'testserver')


def take_control(client, name: str = "tester", lease_s: float = 2.0) -> dict[str, str]:
    """Take control over `client` (TestClient or httpx); returns the headers that act as the
    holder (its credential and name). The lease lapses `lease_s` after the last renewal."""
    taken = client.post("/api/control", json={"name": name, "lease_s": lease_s})
    assert taken.status_code == 200, taken.text
    return {"X-Atconsole-Control": taken.json()["credential"], "X-Atconsole-Client": name}


class RunningApp:
    """A console app under TestClient (lifespan running) that can be restarted on its data dir."""

    def __init__(self, data_dir: Path, database_url: str = "") -> None:
        """`database_url` "" = SQLite in the data dir."""
        self.settings = Settings(
            data_dir=data_dir,
            database_url=database_url,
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


def app_with_sample_sets(
    tmp_path_factory: pytest.TempPathFactory, name: str
) -> Iterator[RunningApp]:
    """For a module fixture: a console on a data dir that already holds 4 sample ATs for each
    shipped part (no jobs), their reachability computed."""
    data_dir = tmp_path_factory.mktemp(name)
    seed_store(data_dir, (sample_at_set(part, 4, seed=1) for part in ("A", "B", "C")))
    running = RunningApp(data_dir)
    try:
        assert running.console.cell_state.runner.wait_idle(JOB_TIMEOUT_S)
        yield running
    finally:
        running.close()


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
    tmp_path_factory: pytest.TempPathFactory,
    generated_data_dir: Path,
    module_databases: Databases,
) -> Iterator[RunningApp]:
    """The app on its own copy of `generated_data_dir`: as after the first start's generation
    jobs finished (database, meshes and AT sets), without running them again per module. On
    PostgreSQL (modules marked `both_backends`) the SQLite database's rows are copied into a
    new PostgreSQL database."""
    data_dir = tmp_path_factory.mktemp("atconsole-data")
    shutil.copytree(generated_data_dir, data_dir, dirs_exist_ok=True)
    url = ""
    if module_databases.backend != "sqlite":
        url = module_databases.copy_of(data_dir / "atconsole.db", data_dir)
    app = RunningApp(data_dir, url)
    try:
        app.wait_idle()
        yield app
    finally:
        app.close()
