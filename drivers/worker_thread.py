"""The one background thread a driver runs (a camera's capture, a glove's receiver, the arm's
state reader): started on connect, asked to stop through an event its loop watches, joined on
disconnect (never by itself)."""

from __future__ import annotations

import threading
from collections.abc import Callable


class WorkerThread:
    """A daemon thread named `name`. Its target loops until `stopping` is set."""

    def __init__(self, name: str) -> None:
        self.name = name
        self.stopping = threading.Event()
        self._thread: threading.Thread | None = None

    @property
    def started(self) -> bool:
        """True from `start()` until `stop()`, whether or not the target is still running."""
        return self._thread is not None

    @property
    def is_alive(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def start(self, target: Callable[..., None], *args: object) -> None:
        """Run `target(*args)` in a new thread, with `stopping` cleared."""
        self.stopping.clear()
        self._thread = threading.Thread(target=target, args=args, name=self.name, daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 2.0) -> None:
        """Set `stopping` and wait up to `timeout` s for the thread (not when called from it)."""
        self.stopping.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=timeout)
