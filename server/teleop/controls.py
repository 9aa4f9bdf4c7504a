"""The operator's enabling switch (deadman) as the control loop sees it.

The deadman is held either until released (a wired enable switch read by a bridge) or for a
short lease that a client renews while its button is held (a browser page): a lost client
therefore releases it by itself. The e-stop and driver-fault latches are the console's, not
the loop's (server/safety/latch.py); pressing the e-stop also releases the deadman here.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable

DEADMAN_LEASE_S = 0.3
"""How long one renewal of a leased deadman keeps it held (s)."""
MAX_DEADMAN_LEASE_S = 5.0


class OperatorControls:
    """A thread-safe deadman; `deadman_held(now)` is read once per cycle."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._deadman_until = -math.inf

    def press_deadman(self, lease: float | None = None) -> None:
        """Hold the deadman until `release_deadman()` (lease None) or for `lease` s from now."""
        if lease is not None and not (math.isfinite(lease) and 0 < lease <= MAX_DEADMAN_LEASE_S):
            raise ValueError(
                f"deadman lease must be in (0, {MAX_DEADMAN_LEASE_S:g}] s, got {lease!r}"
            )
        with self._lock:
            self._deadman_until = math.inf if lease is None else self._clock() + lease

    def release_deadman(self) -> None:
        with self._lock:
            self._deadman_until = -math.inf

    def deadman_held(self, now: float | None = None) -> bool:
        now = self._clock() if now is None else now
        with self._lock:
            return now <= self._deadman_until
