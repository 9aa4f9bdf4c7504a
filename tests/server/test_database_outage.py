"""The console survives its PostgreSQL server going away and coming back: while it is down the
routes answer 503 with the reason and a Retry-After (never a 500); once it is back the same app
answers again (pre-ping replaces the dead pooled connections); a read whose connection is cut
mid-query is tried again, a write is not."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import event

from server.storage import DatabaseUnavailableError, StorageError, Store
from server.storage.schema import check_database
from server.web.database_errors import RETRY_AFTER_S
from tests.server.conftest import JOB_TIMEOUT_S, RunningApp
from tests.support.postgres import PostgresServer
from tests.support.store_samples import MICROWAVE, component_id, sample_at_set, seed_store

pytestmark = pytest.mark.postgresql_only
READS = ("/api/lock", "/api/components", "/api/jobs", "/api/trials", "/api/trials/rates",
         "/api/demos")  # fmt: skip


@pytest.fixture
def app_on_postgres(
    database_url: str, tmp_path: Path, postgres_server: PostgresServer
) -> Iterator[RunningApp]:
    data_dir = tmp_path / "data"
    seed_store(data_dir, (sample_at_set(p, 3, seed=3) for p in ("A", "B", "C")), database_url)
    app = RunningApp(data_dir, database_url)
    try:
        assert app.console.cell_state.runner.wait_idle(JOB_TIMEOUT_S)
        yield app
    finally:
        if not postgres_server.running():
            postgres_server.start()
        app.close()


def test_the_console_answers_503_while_the_database_is_down_and_recovers(
    app_on_postgres: RunningApp, postgres_server: PostgresServer
) -> None:
    client = app_on_postgres.client
    at = client.get("/api/components").json()[0]
    at_id = client.get(f"/api/components/{at['id']}/ats").json()[0]["id"]
    assert client.post("/api/trials", json={"success": True, "at_id": at_id}).status_code == 201
    for path in READS:
        assert client.get(path).status_code == 200, path

    postgres_server.stop()  # connections ended, nothing listens any more
    try:
        for path in READS:
            answer = client.get(path)
            assert answer.status_code == 503, (path, answer.status_code, answer.text)
            assert "the database" in answer.json()["detail"]
            assert "is unavailable" in answer.json()["detail"]
            assert answer.headers["retry-after"] == str(RETRY_AFTER_S)
        refused = client.post("/api/trials", json={"success": False, "at_id": at_id})
        assert refused.status_code == 503
        locked = client.put("/api/lock", json={"at_id": at_id, "confirm_unreachable": True})
        assert locked.status_code == 503, locked.text
        assert "password" not in refused.text.lower()
        with pytest.raises(StorageError, match="cannot reach the database postgresql"):
            check_database(app_on_postgres.settings.database_url)  # what `atconsole serve` says
    finally:
        postgres_server.start()

    for path in READS:  # the same app, its pool's dead connections replaced
        assert client.get(path).status_code == 200, path
    trials = client.get("/api/trials").json()["trials"]
    assert [t["success"] for t in trials] == [True]  # the refused write was not applied
    locked = client.put("/api/lock", json={"at_id": at_id, "confirm_unreachable": True})
    assert locked.status_code == 200 and client.get("/api/lock").json()["at_id"] == at_id

    postgres_server.stop()  # a restart while the console is idle: no request sees it down
    postgres_server.start()
    for path in READS:  # the pooled connections are dead; pre-ping replaces them unseen
        assert client.get(path).status_code == 200, path


def _cut_own_connection_once(store: Store, server: PostgresServer, statement_start: str) -> list:
    """Before the first statement starting with `statement_start`, the server ends the
    connection about to run it (pg_terminate_backend from another connection): a real cut."""
    cut: list[int] = []

    @event.listens_for(store.engine, "before_cursor_execute")
    def _cut(connection, cursor, statement, parameters, context, executemany) -> None:
        if cut or not statement.lstrip().upper().startswith(statement_start):
            return
        pid = connection.connection.dbapi_connection.info.backend_pid
        with server.admin() as admin:
            admin.execute("SELECT pg_terminate_backend(%s)", (pid,))
        cut.append(pid)

    return cut


def test_a_read_cut_mid_query_is_tried_again_and_a_write_is_not(
    database_url: str, tmp_path: Path, postgres_server: PostgresServer
) -> None:
    store = Store(database_url, tmp_path)
    try:
        store.add_appliance_from_file(MICROWAVE)
        at_id = store.save_at_set(component_id(store, "C"), None, sample_at_set()).at_ids[0]
        cut = _cut_own_connection_once(store, postgres_server, "SELECT")
        assert [c.name for c in store.list_components()] == ["A", "B", "C"]  # retried
        assert len(cut) == 1  # the first attempt was really cut

        cut = _cut_own_connection_once(store, postgres_server, "INSERT")
        with pytest.raises(DatabaseUnavailableError, match="is unavailable"):
            store.add_extraction_trial(at_id, True, "cut off")
        assert len(cut) == 1 and store.list_extraction_trials() == []  # not applied, not retried
        assert store.add_extraction_trial(at_id, True, "again").note == "again"
    finally:
        store.close()
