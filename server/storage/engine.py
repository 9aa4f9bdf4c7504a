"""Database engines for any SQLAlchemy URL (SQLite set up for threads and foreign keys; a server
database with pre-ping and a connect timeout, so a restarted server is reconnected to)."""

from __future__ import annotations

from typing import Any

from sqlalchemy import Engine, create_engine, event, make_url
from sqlalchemy.pool import StaticPool

CONNECT_TIMEOUT_S = 5  # a server that does not answer: DatabaseUnavailableError, not a hang


def make_engine(database_url: str) -> Engine:
    """An engine for `database_url`; SQLite gets cross-thread use, a 30 s busy timeout and
    foreign keys on, an in-memory SQLite one shared connection."""
    if not database_url.startswith("sqlite"):
        options: dict[str, Any] = {"pool_pre_ping": True}  # connections the server dropped
        if make_url(database_url).get_backend_name() == "postgresql":
            options["connect_args"] = {"connect_timeout": CONNECT_TIMEOUT_S}
        return create_engine(database_url, **options)
    options: dict[str, Any] = {"connect_args": {"check_same_thread": False, "timeout": 30}}
    if database_url in ("sqlite://", "sqlite:///:memory:"):
        options["poolclass"] = StaticPool
    engine = create_engine(database_url, **options)

    @event.listens_for(engine, "connect")
    def _foreign_keys_on(connection: Any, _record: Any) -> None:
        cursor = connection.cursor()
        cursor.execute("PRAGMA foreign_keys=ON")
        cursor.close()

    return engine
