"""The operator's switches as the control loop sees them: deadman, e-stop, re-arm, clear fault.

The deadman is held either until released (a wired enable switch read by a bridge) or for a
short lease that a client renews while its button is held (a browser page): a lost client
therefore releases it by itself. E-stop, re-arm and clear-fault are requests consumed by the
next cycle; the safety layer (server/safety.py) latches the e-stop until it is re-armed.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass

DEADMAN_LEASE_S = 0.3
"""How long one renewal of a leased deadman keeps it held (s)."""


@dataclass(frozen=True)
class ControlSnapshot:
    """What one cycle passes to the safety layer."""

    deadman: bool
    estop: bool
    rearm: bool
    clear_fault: bool


class OperatorControls:
    """Thread-safe operator switches; `take(now)` reads them once per cycle."""

    def __init__(self, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._lock = threading.Lock()
        self._deadman_until = -math.inf
        self._estop = self._rearm = self._clear_fault = False

    def press_deadman(self, lease: float | None = None) -> None:
        """Hold the deadman until `release_deadman()` (lease None) or for `lease` s from now."""
        if lease is not None and not (math.isfinite(lease) and 0 < lease <= 5.0):
            raise ValueError(f"deadman lease must be in (0, 5] s, got {lease!r}")
        with self._lock:
            self._deadman_until = math.inf if lease is None else self._clock() + lease

    def release_deadman(self) -> None:
        with self._lock:
            self._deadman_until = -math.inf

    def deadman_held(self, now: float | None = None) -> bool:
        now = self._clock() if now is None else now
        with self._lock:
            return now <= self._deadman_until

    def press_estop(self) -> None:
        """Stop now; the safety layer latches it and releases the deadman here."""
        with self._lock:
            self._estop = True
            self._deadman_until = -math.inf

    def request_rearm(self) -> None:
        with self._lock:
            self._rearm = True

    def request_clear_fault(self) -> None:
        with self._lock:
            self._clear_fault = True

    def take(self, now: float) -> ControlSnapshot:
        """The switches at `now`; one-shot requests are consumed."""
        with self._lock:
            snapshot = ControlSnapshot(
                deadman=now <= self._deadman_until,
                estop=self._estop,
                rearm=self._rearm,
                clear_fault=self._clear_fault,
            )
            self._estop = self._rearm = self._clear_fault = False
        return snapshot
