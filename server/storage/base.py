"""The Store's foundation: the database engine, short transactions and row lookup.

`Store` (server/storage/store.py) is assembled from this base and one query class per table
group (jobs, lock and trials), so each file keeps one role.
"""

from __future__ import annotations

import functools
import hashlib
import logging
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, ParamSpec, Self, TypeVar

import numpy as np
from numpy.typing import ArrayLike
from sqlalchemy import make_url
from sqlalchemy.exc import DBAPIError, InterfaceError, OperationalError
from sqlalchemy.orm import Session, sessionmaker

from server.storage.engine import make_engine
from server.storage.errors import DatabaseUnavailableError, NotFoundError, StorageError
from server.storage.schema import migrate

if TYPE_CHECKING:
    from server.core.settings import Settings

logger = logging.getLogger(__name__)

MESH_DIR = "meshes"
READ_RETRY_DELAYS_S = (0.05, 0.5)  # an idempotent read is tried again after these pauses

P = ParamSpec("P")
R = TypeVar("R")


def unavailable(error: DBAPIError) -> bool:
    """Whether a database error means the database cannot be reached right now (connection
    refused or cut, server shutting down, SQLite locked), not that the statement was wrong."""
    if error.connection_invalidated or isinstance(error, InterfaceError):
        return True
    if not isinstance(error, OperationalError):
        return False
    text = str(error.orig).lower()
    return not ("no such table" in text or "no such column" in text or "syntax error" in text)


def idempotent_read(method: Callable[P, R]) -> Callable[P, R]:
    """A Store method that only reads: tried again (READ_RETRY_DELAYS_S) when the database was
    unavailable, e.g. its connection was cut by a server restart mid-query. Writes are never
    retried here: a write cut off at commit may have been applied."""

    @functools.wraps(method)
    def retrying(*args: P.args, **kwargs: P.kwargs) -> R:
        for delay in READ_RETRY_DELAYS_S:
            try:
                return method(*args, **kwargs)
            except DatabaseUnavailableError as e:
                logger.warning("%s: %s; trying again in %.2f s", method.__name__, e, delay)
                time.sleep(delay)
        return method(*args, **kwargs)

    return retrying


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def checked_matrix(value: ArrayLike, shape: tuple[int, ...], what: str) -> list[Any]:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise StorageError(f"{what} must be finite numbers of shape {shape}, got {array.shape}")
    return array.tolist()


class StoreBase:
    """One database and data dir. Every method runs in its own short transaction, so one Store
    can be shared by request handlers and the job thread."""

    def __init__(self, database_url: str, data_dir: str | Path) -> None:
        self.data_dir = Path(data_dir)
        (self.data_dir / MESH_DIR).mkdir(parents=True, exist_ok=True)
        self.engine = make_engine(database_url)
        self._shown_url = make_url(database_url).render_as_string(hide_password=True)
        self.schema_version = migrate(self.engine)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)
        logger.info("store open: %s (schema v%d)", self.engine.url, self.schema_version)

    @classmethod
    def from_settings(cls, settings: Settings) -> Self:
        """From `server.core.settings.Settings` (database_url, data_dir)."""
        return cls(settings.database_url, settings.data_dir)

    def close(self) -> None:
        self.engine.dispose()

    @contextmanager
    def _transaction(self) -> Iterator[Session]:
        """A short transaction; DatabaseUnavailableError when the database cannot be reached."""
        try:
            with self._sessions.begin() as session:
                yield session
        except DBAPIError as e:
            if not unavailable(e):
                raise
            reason = str(e.orig).strip().splitlines()[0] if e.orig else type(e).__name__
            raise DatabaseUnavailableError(
                f"the database {self._shown_url} is unavailable: {reason}"
            ) from e

    # --- helpers -----------------------------------------------------------------------------
    @staticmethod
    def _get(session: Session, model: type[Any], row_id: int) -> Any:
        row = session.get(model, row_id)
        if row is None:
            raise NotFoundError(f"no {model.__tablename__} row with id {row_id}")
        return row
