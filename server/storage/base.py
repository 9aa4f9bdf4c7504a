"""The Store's foundation: the database engine, short transactions and row lookup.

`Store` (server/storage/store.py) is assembled from this base and one query class per table
group (jobs, lock and trials), so each file keeps one role.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Any, Self

import numpy as np
from numpy.typing import ArrayLike
from sqlalchemy.orm import Session, sessionmaker

from server.storage.engine import make_engine
from server.storage.errors import NotFoundError, StorageError
from server.storage.schema import migrate

if TYPE_CHECKING:
    from server.core.settings import Settings

logger = logging.getLogger(__name__)

MESH_DIR = "meshes"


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
        with self._sessions.begin() as session:
            yield session

    # --- helpers -----------------------------------------------------------------------------
    @staticmethod
    def _get(session: Session, model: type[Any], row_id: int) -> Any:
        row = session.get(model, row_id)
        if row is None:
            raise NotFoundError(f"no {model.__tablename__} row with id {row_id}")
        return row
