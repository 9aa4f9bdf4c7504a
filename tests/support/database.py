"""The database back ends the tests run on: SQLite always, PostgreSQL too for modules marked
`both_backends` (one throwaway server per session, a fresh database per test).

Fixtures (imported by tests/conftest.py):
- `backend`: "sqlite" or "postgresql" (parametrised for `both_backends` modules, else "sqlite");
- `postgres_server`: the session's PostgresServer (skips, or fails under
  ATCONSOLE_REQUIRE_POSTGRES=1, when this machine has none);
- `databases` (`module_databases` for module fixtures): makes fresh, empty databases of the
  test's back end (`new_url(folder)`), all dropped at the end of the test (module);
- `database_url`: one such database.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import create_engine, select, text

from tests.support.postgres import PostgresServer, PostgresUnavailable

BACKENDS = ("sqlite", "postgresql")
REQUIRE_ENV = "ATCONSOLE_REQUIRE_POSTGRES"


def postgres_required() -> bool:
    return os.environ.get(REQUIRE_ENV, "") not in ("", "0")


class Databases:
    """Fresh databases of one back end; `drop_all()` removes the PostgreSQL ones made."""

    def __init__(self, backend: str, server: PostgresServer | None) -> None:
        self.backend, self.server = backend, server
        self._made: list[str] = []

    def new_url(self, folder: Path, name: str = "atconsole.db") -> str:
        """A new empty database: a SQLite file `folder/name`, or a new PostgreSQL database."""
        if self.backend == "sqlite":
            folder.mkdir(parents=True, exist_ok=True)
            return f"sqlite:///{folder / name}"
        assert self.server is not None
        database = self.server.create_database()
        self._made.append(database)
        return self.server.url(database)

    def copy_of(self, sqlite_file: Path, folder: Path) -> str:
        """A database holding what the SQLite database `sqlite_file` holds."""
        url = self.new_url(folder, "copy.db")
        copy_rows(f"sqlite:///{sqlite_file}", url)
        return url

    def drop_all(self) -> None:
        while self._made:
            assert self.server is not None
            self.server.drop_database(self._made.pop())


def copy_rows(source_url: str, target_url: str) -> None:
    """Copy every table of a migrated console database into an empty one (same schema created
    first by the Store's migrations), then move PostgreSQL's id sequences past the copied ids."""
    from server.storage.models import Base
    from server.storage.schema import migrate, schema_version

    source, target = create_engine(source_url), create_engine(target_url)
    try:
        migrate(target)
        tables = [schema_version, *Base.metadata.sorted_tables]
        with source.connect() as read, target.begin() as write:
            write.execute(schema_version.delete())
            for table in tables:
                rows = [dict(r) for r in read.execute(select(table)).mappings()]
                if rows:
                    write.execute(table.insert(), rows)
            if target.dialect.name == "postgresql":
                for table in Base.metadata.sorted_tables:
                    write.execute(
                        text(
                            f"SELECT setval(pg_get_serial_sequence('{table.name}', 'id'), "
                            f"COALESCE((SELECT max(id) FROM {table.name}), 0) + 1, false)"
                        )
                    )
    finally:
        source.dispose()
        target.dispose()


@pytest.fixture(scope="session")
def postgres_server() -> Iterator[PostgresServer]:
    try:
        server = PostgresServer()
    except PostgresUnavailable as e:
        if postgres_required():
            pytest.fail(f"{REQUIRE_ENV} is set but PostgreSQL cannot run here: {e}")
        pytest.skip(f"PostgreSQL tests skipped: {e}")
    try:
        server.start()
        yield server
    finally:
        server.remove()


@pytest.fixture(scope="session")
def backend(request: pytest.FixtureRequest) -> str:
    return getattr(request, "param", "sqlite")


@pytest.fixture
def databases(request: pytest.FixtureRequest, backend: str) -> Iterator[Databases]:
    server = request.getfixturevalue("postgres_server") if backend == "postgresql" else None
    made = Databases(backend, server)
    try:
        yield made
    finally:
        made.drop_all()


@pytest.fixture(scope="module")
def module_databases(request: pytest.FixtureRequest, backend: str) -> Iterator[Databases]:
    """`databases` for module-scoped fixtures (a running app shared by a module's tests)."""
    server = request.getfixturevalue("postgres_server") if backend == "postgresql" else None
    made = Databases(backend, server)
    try:
        yield made
    finally:
        made.drop_all()


@pytest.fixture
def database_url(databases: Databases, tmp_path: Path) -> str:
    return databases.new_url(tmp_path)


def parametrize_backends(metafunc: pytest.Metafunc) -> None:
    """For tests/conftest.py's pytest_generate_tests: both back ends for `both_backends`, only
    PostgreSQL for `postgresql_only` (what only a server shows, where SQLite would repeat a
    slow test for nothing)."""
    if "backend" not in metafunc.fixturenames:
        return
    if metafunc.definition.get_closest_marker("postgresql_only") is not None:
        metafunc.parametrize("backend", ["postgresql"], indirect=True, scope="session")
    elif metafunc.definition.get_closest_marker("both_backends") is not None:
        metafunc.parametrize("backend", BACKENDS, indirect=True, scope="session")
