"""Warnings that would repeat every cycle, aggregated: at most one log line per reason per
period, the first at once and the next with how many were held back in between."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

DEFAULT_PERIOD_S = 1.0


@dataclass
class _Window:
    started: float
    held_back: int = 0


class AggregatedWarnings:
    """`warn(reason, message)` logs `message` at WARNING unless `reason` was logged less than
    `period_s` s ago; then it counts it (debug) and the next line logged says how many."""

    def __init__(
        self,
        logger: logging.Logger,
        period_s: float = DEFAULT_PERIOD_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self._logger = logger
        self._period_s = period_s
        self._clock = clock
        self._windows: dict[str, _Window] = {}
        self._lock = threading.Lock()

    def warn(self, reason: str, message: str) -> bool:
        """Log or count one occurrence; True when a line was logged at WARNING."""
        now = self._clock()
        with self._lock:
            window = self._windows.get(reason)
            if window is not None and now - window.started < self._period_s:
                window.held_back += 1
                self._logger.debug("%s", message)
                return False
            held_back = window.held_back if window is not None else 0
            elapsed = now - window.started if window is not None else 0.0
            self._windows[reason] = _Window(now)
        if held_back:
            self._logger.warning(
                "%s (and %d more %s in the last %.1f s)", message, held_back, reason, elapsed
            )
        else:
            self._logger.warning("%s", message)
        return True
