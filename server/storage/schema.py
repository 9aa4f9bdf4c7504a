"""Versioned database schema: numbered migrations, applied in order, recorded in schema_version."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

from sqlalchemy import (
    Column,
    Connection,
    DateTime,
    Engine,
    Integer,
    MetaData,
    Table,
    func,
    inspect,
    select,
    text,
)

from server.storage.errors import StorageError
from server.storage.models import (
    Base,
    CellRegistrationRow,
    EpisodeRow,
    ExtractionTrialRow,
    GenerationJobRow,
    utc_now,
)

logger = logging.getLogger(__name__)

Migration = tuple[int, str, Callable[[Connection], None]]  # (version, description, apply)

_version_metadata = MetaData()
schema_version = Table(
    "schema_version",
    _version_metadata,
    Column("version", Integer, primary_key=True),
    Column("applied_at", DateTime(timezone=True), nullable=False),
)


def _v1_create_tables(connection: Connection) -> None:
    # Later migrations must be written against the database (add a column only if it is
    # missing, ...): version 1 creates the tables as the ORM models currently define them.
    Base.metadata.create_all(connection, checkfirst=True)


_V2_AT_COLUMNS = (
    ("contact_actuation", "JSON"),
    ("target_joint_positions", "JSON"),
    ("fingers_without_contact", "JSON"),
    ("approach", "JSON"),
    ("validation", "JSON"),
    ("robustness", "FLOAT"),
)


def _v2_validated_ats(connection: Connection) -> None:
    # Sets stored before dynamic validation stay (their extraction trials keep their history)
    # as format 1, which the console no longer offers; a lock on one of their ATs is released.
    columns = {c["name"] for c in inspect(connection).get_columns("at_sets")}
    if "format_version" not in columns:
        connection.execute(
            text("ALTER TABLE at_sets ADD COLUMN format_version INTEGER NOT NULL DEFAULT 1")
        )
    at_columns = {c["name"] for c in inspect(connection).get_columns("ats")}
    for name, kind in _V2_AT_COLUMNS:
        if name not in at_columns:
            connection.execute(text(f"ALTER TABLE ats ADD COLUMN {name} {kind}"))
    connection.execute(
        text(
            "UPDATE target_lock SET at_id = NULL WHERE at_id IN (SELECT ats.id FROM ats "
            "JOIN at_sets ON ats.at_set_id = at_sets.id WHERE at_sets.format_version < 2)"
        )
    )


def _v3_cell(connection: Connection) -> None:
    # Registrations of the appliance in a cell, and each AT's reachability in one.
    CellRegistrationRow.__table__.create(connection, checkfirst=True)
    if "reachability" not in {c["name"] for c in inspect(connection).get_columns("ats")}:
        connection.execute(text("ALTER TABLE ats ADD COLUMN reachability JSON"))


def _v4_episodes(connection: Connection) -> None:
    # Recorded demonstrations (their samples live in files under the data dir).
    EpisodeRow.__table__.create(connection, checkfirst=True)


def _v5_job_owners_and_history_indexes(connection: Connection) -> None:
    # Several consoles on one database: each job's owner and heartbeat (a restarted or vanished
    # console's jobs are failed, another's are left alone). Indexes for the history read a page
    # at a time (jobs of a component, trials of an AT, open episodes).
    table = GenerationJobRow.__table__
    columns = {c["name"] for c in inspect(connection).get_columns("generation_jobs")}
    for name in ("owner", "heartbeat_at"):
        if name not in columns:
            kind = table.c[name].type.compile(dialect=connection.dialect)
            connection.execute(text(f"ALTER TABLE generation_jobs ADD COLUMN {name} {kind}"))
    for model in (GenerationJobRow, ExtractionTrialRow, EpisodeRow):
        for index in model.__table__.indexes:
            index.create(connection, checkfirst=True)


def _v6_not_holding(connection: Connection) -> None:
    # A set without ATs keeps its best caging grasps that did not hold in simulation.
    if "not_holding" not in {c["name"] for c in inspect(connection).get_columns("at_sets")}:
        connection.execute(text("ALTER TABLE at_sets ADD COLUMN not_holding JSON"))


MIGRATIONS: tuple[Migration, ...] = (
    (
        1,
        "appliances, components, AT sets, ATs, generation jobs, target lock, extraction trials",
        _v1_create_tables,
    ),
    (
        2,
        "validated ATs: commanded posture, approach, validation, robustness; set format version",
        _v2_validated_ats,
    ),
    (3, "cell registrations; per-AT reachability in the cell", _v3_cell),
    (4, "recorded demonstration episodes", _v4_episodes),
    (
        5,
        "generation jobs' owner console and heartbeat; indexes for paged history",
        _v5_job_owners_and_history_indexes,
    ),
    (6, "a set's caging grasps that did not hold, shown on request", _v6_not_holding),
)


def current_version(engine: Engine) -> int:
    """The schema version of the database (0 for an empty database)."""
    if not inspect(engine).has_table("schema_version"):
        return 0
    with engine.connect() as connection:
        return int(connection.execute(select(func.max(schema_version.c.version))).scalar() or 0)


def newer_schema_message(version: int, known: int) -> str:
    return (
        f"database schema version {version} is newer than this atconsole "
        f"(knows versions up to {known}); upgrade atconsole"
    )


def check_database(database_url: str) -> int:
    """Before serving: that the database answers and its schema is one this code can migrate
    (not newer than it knows). Returns its version; raises StorageError saying what is wrong,
    with the URL's password hidden."""
    from sqlalchemy import make_url
    from sqlalchemy.exc import SQLAlchemyError

    from server.storage.engine import make_engine

    url = make_url(database_url)
    shown = url.render_as_string(hide_password=True)
    if url.get_backend_name() == "sqlite" and url.database not in (None, "", ":memory:"):
        from pathlib import Path

        if not Path(url.database).exists():
            return 0  # a fresh data dir: the Store creates the file
    engine = make_engine(database_url)
    try:
        version = current_version(engine)
    except SQLAlchemyError as e:
        reason = str(getattr(e, "orig", None) or e).strip().splitlines()[0]
        raise StorageError(f"cannot reach the database {shown}: {reason}") from e
    finally:
        engine.dispose()
    if version > len(MIGRATIONS):
        raise StorageError(f"{shown}: {newer_schema_message(version, len(MIGRATIONS))}")
    return version


def migrate(engine: Engine, migrations: Sequence[Migration] = MIGRATIONS) -> int:
    """Apply the migrations the database has not had yet, each in its own transaction.

    Idempotent: a database already at the latest version is left alone. Returns the version.
    Raises StorageError if the database is newer than the migrations known here.
    """
    versions = [m[0] for m in migrations]
    if versions != list(range(1, len(versions) + 1)):
        raise StorageError(f"migrations must be numbered 1, 2, ... in order, got {versions}")
    _version_metadata.create_all(engine, checkfirst=True)
    version = current_version(engine)
    if version > len(migrations):
        raise StorageError(newer_schema_message(version, len(migrations)))
    for number, description, apply in migrations[version:]:
        with engine.begin() as connection:
            apply(connection)
            connection.execute(schema_version.insert().values(version=number, applied_at=utc_now()))
        logger.info("database schema migrated to version %d: %s", number, description)
        version = number
    return version
