"""Persistent state of the console: SQLAlchemy tables, versioned schema and the typed Store."""

from __future__ import annotations

from server.storage.engine import make_engine
from server.storage.errors import DatabaseUnavailableError, NotFoundError, StorageError
from server.storage.records import (
    ApplianceRecord,
    ATRecord,
    ATSetRecord,
    ATSuccessRate,
    ComponentRecord,
    ExtractionTrial,
    JobRecord,
    SuccessRate,
    SuccessRates,
    TargetLock,
)
from server.storage.schema import MIGRATIONS, current_version, migrate
from server.storage.store import Store
from server.storage.trials import CSV_COLUMNS

__all__ = [
    "CSV_COLUMNS",
    "MIGRATIONS",
    "DatabaseUnavailableError",
    "ATRecord",
    "ATSetRecord",
    "ATSuccessRate",
    "ApplianceRecord",
    "ComponentRecord",
    "ExtractionTrial",
    "JobRecord",
    "NotFoundError",
    "StorageError",
    "Store",
    "SuccessRate",
    "SuccessRates",
    "TargetLock",
    "current_version",
    "make_engine",
    "migrate",
]
