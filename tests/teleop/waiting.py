"""Waiting in the teleoperation tests: on bounded conditions, never on fixed windows."""

from __future__ import annotations

import time
from collections.abc import Callable


def wait_until(predicate: Callable[[], object], timeout: float = 5.0, period: float = 0.005):
    """Poll `predicate` until it is truthy or `timeout` s passed; returns its last value."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(period)
    return predicate()


def wait_cycles(loop, count: int = 20, timeout: float = 10.0) -> None:
    """Block until the loop ran `count` more control cycles: a negative check ("nothing was
    sent") then covers that many chances to send, however loaded the machine is."""
    target = loop.status().cycles + count
    assert wait_until(lambda: loop.status().cycles >= target, timeout), (
        f"the loop ran fewer than {count} cycles in {timeout} s"
    )
