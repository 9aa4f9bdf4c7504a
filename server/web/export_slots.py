"""Bounded bulk downloads: one export at a time per client and a few in all, so exports cannot
fill the server's threads; beyond that the answer is 429 with Retry-After."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from contextlib import contextmanager

from server.errors import ConsoleError

RETRY_AFTER_S = 5


class ExportBusyError(ConsoleError):
    """An export is already running for this client (or too many in all)."""


class ExportSlots:
    """`slot(client)` holds one of `total` export slots, at most one per client."""

    def __init__(self, total: int = 2) -> None:
        self._lock = threading.Lock()
        self._running: set[str] = set()
        self._total = total

    @contextmanager
    def slot(self, client: str) -> Iterator[None]:
        with self._lock:
            if client in self._running:
                raise ExportBusyError("an export of yours is running: wait for it to finish")
            if len(self._running) >= self._total:
                raise ExportBusyError(f"{self._total} exports are running: retry shortly")
            self._running.add(client)
        try:
            yield
        finally:
            with self._lock:
                self._running.discard(client)
