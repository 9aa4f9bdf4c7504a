"""Persistent state of the console: SQLAlchemy tables, versioned schema and the typed Store."""

from __future__ import annotations

from server.storage.errors import NotFoundError, StorageError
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
from server.storage.store import CSV_COLUMNS, Store, make_engine

__all__ = [
    "CSV_COLUMNS",
    "MIGRATIONS",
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
