"""Errors raised by the console's storage."""

from __future__ import annotations

from server.errors import ServerError


class StorageError(ServerError):
    """Base error of the storage package (bad input, inconsistent or unreadable stored data)."""


class NotFoundError(StorageError, LookupError):
    """No row with the requested id (appliance, component, AT, job)."""


class DatabaseUnavailableError(StorageError):
    """The database cannot be reached (down, restarting, connection cut, SQLite locked): the
    request may succeed later; the console answers 503."""
