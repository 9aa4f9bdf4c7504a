"""A fixed-rate loop for driver threads: steady period, no catch-up bursts when it falls behind."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable

logger = logging.getLogger(__name__)


def run_at_rate(
    stop: threading.Event, rate_hz: float, step: Callable[[float], None], name: str
) -> None:
    """Call `step(now)` (now = time.monotonic()) every 1/rate_hz s until `stop` is set.

    A loop more than one period late (a loaded machine) resynchronises instead of bursting.
    """
    period = 1.0 / rate_hz
    next_t = time.monotonic()
    while not stop.is_set():
        step(time.monotonic())
        next_t += period
        delay = next_t - time.monotonic()
        if delay < -period:
            logger.debug("%s loop %.1f ms late", name, -delay * 1e3)
            next_t, delay = time.monotonic(), 0.0
        stop.wait(max(delay, 0.0))
