"""A bounded pool for the upload parser: a few parses at once, a queue behind them, then 503.

Each parse is still its own limited child process (server/uploads/mesh_probe.py); the pool only
bounds how many run at once, so that concurrent uploads wait for a core instead of sharing it and
being refused by a clock. When the queue is full, `admission()` raises ParseQueueFullError with the
seconds after which a retry is likely to be admitted.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

from anyio import to_thread

from server.errors import ServerError
from server.uploads.mesh_probe import MeshSummary, probe_mesh

logger = logging.getLogger(__name__)

FIRST_ESTIMATE_S = 1.5  # one small mesh: interpreter start, imports, parse
RETRY_AFTER_MAX_S = 120


class ParseQueueFullError(ServerError):
    """Every parse slot is busy and the queue behind them is full."""

    def __init__(self, retry_after_s: int, message: str) -> None:
        super().__init__(message)
        self.retry_after_s = retry_after_s


class ParsePool:
    """At most `slots` parses run at once and up to `queue` more wait (first come, first
    served); `cpu_s` and `memory_mb` limit each parse."""

    def __init__(self, slots: int, queue: int, cpu_s: float, memory_mb: int) -> None:
        if slots < 1 or queue < 0:
            raise ValueError(f"slots must be >= 1 and queue >= 0, got {slots}, {queue}")
        self.slots, self.queue = slots, queue
        self.cpu_s, self.memory_mb = cpu_s, memory_mb
        self._running = asyncio.Semaphore(slots)
        self._admitted = 0  # requests holding a place: running or waiting
        self._mean_s = FIRST_ESTIMATE_S

    @property
    def admitted(self) -> int:
        return self._admitted

    def retry_after_s(self) -> int:
        """Seconds until the queue has likely moved on by one round of slots."""
        rounds = max(1.0, self._admitted / self.slots)
        return int(min(RETRY_AFTER_MAX_S, max(1, math.ceil(rounds * self._mean_s))))

    @asynccontextmanager
    async def admission(self) -> AsyncIterator[None]:
        """Hold a place in the pool for one upload (taken before its body is staged)."""
        if self._admitted >= self.slots + self.queue:
            retry = self.retry_after_s()
            logger.warning("upload refused: %d parses running or queued", self._admitted)
            raise ParseQueueFullError(
                retry,
                f"the server is parsing {self._admitted} uploads already "
                f"({self.slots} at a time, {self.queue} queued); retry in {retry} s",
            )
        self._admitted += 1
        try:
            yield
        finally:
            self._admitted -= 1

    async def probe(self, path: Path, units: str, display_name: str | None = None) -> MeshSummary:
        """Parse `path` once a slot is free (call it inside `admission()`); refusals name the
        file `display_name` (default: its own name)."""
        async with self._running:
            started = time.monotonic()
            try:
                return await to_thread.run_sync(
                    probe_mesh, path, units, self.cpu_s, self.memory_mb, display_name
                )
            finally:
                elapsed = time.monotonic() - started
                self._mean_s = 0.8 * self._mean_s + 0.2 * elapsed


__all__ = ["ParsePool", "ParseQueueFullError"]
