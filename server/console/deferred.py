"""Calls into parts of the console that are not built yet: job and reachability events and a
browser connecting while the console is being built are held, in order, until it is whole."""

from __future__ import annotations

import threading
from collections.abc import Callable


class DeferredCalls:
    """Holds calls until `open()`, then makes them in the order they came; later calls are made
    at once, on the caller's thread."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._held: list[Callable[[], None]] | None = []

    def call(self, fn: Callable[[], None]) -> None:
        with self._lock:
            if self._held is not None:
                self._held.append(fn)
                return
        fn()

    def open(self) -> None:
        """Make the held calls (and any that arrive meanwhile, after them), then stop holding."""
        while True:
            with self._lock:
                assert self._held is not None, "opened twice"
                if not self._held:
                    self._held = None
                    return
                batch, self._held = self._held, []
            for fn in batch:
                fn()
