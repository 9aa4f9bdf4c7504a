"""A core of its own for the tracking process: this process's threads move off it meanwhile;
on that core, the camera's capture thread goes before the landmark model's threads.

Pinning the tracking process to a core keeps the landmark model off the others, but not the
loop off its core: a glove frame's thread woken on the core the model is busy on waited for it
(glove -> hand p99 2.5-4.7 ms on 2 cores, 1.4-1.7 ms with the loop's process kept off that
core; docs/performance.md). On the tracking core itself a frame due while the model's threads
ran waited for them before it was decoded (`grab` p99 8.2 ms, 5.8 ms with the model's threads
niced). Linux only (per-thread affinity and niceness); elsewhere a no-op.
"""

from __future__ import annotations

import logging
import os
from pathlib import Path

logger = logging.getLogger(__name__)

_TASKS = Path("/proc/self/task")


def _thread_ids() -> list[int]:
    try:
        return [int(name) for name in os.listdir(_TASKS)]
    except OSError:
        return []


def _set_affinity(cores: set[int]) -> None:
    """Every thread of this process to `cores` (threads started later inherit their starter's)."""
    for tid in _thread_ids():
        try:
            os.sched_setaffinity(tid, cores)
        except (ProcessLookupError, PermissionError):
            pass  # the thread ended meanwhile, or may not be moved


class CoreReservation:
    """Keeps this process's threads off one core until released."""

    def __init__(self) -> None:
        self._before: set[int] | None = None
        self.core: int | None = None

    def reserve(self, core: int) -> bool:
        """Move every thread of this process off `core`; False (nothing changed) if it cannot:
        no per-thread affinity here, or `core` is the only one this process may use."""
        if self._before is not None or not hasattr(os, "sched_getaffinity"):
            return False
        before = set(os.sched_getaffinity(0))
        others = before - {core}
        if not others or core not in before:
            return False
        _set_affinity(others)
        self._before, self.core = before, core
        logger.info("core %d reserved for wrist tracking: this process runs on %s", core, others)
        return True

    def release(self) -> None:
        """Give the core back to every thread of this process (a no-op if none is reserved)."""
        if self._before is None:
            return
        _set_affinity(self._before)
        self._before = self.core = None

    @property
    def reserved(self) -> bool:
        return self._before is not None


MODEL_NICENESS = 5
"""How much lower the tracking process's model threads run than its camera's (nice steps)."""


def thread_ids() -> set[int]:
    """This process's threads (Linux; empty elsewhere)."""
    return set(_thread_ids())


def favour_threads_started_since(before: set[int], niceness: int = MODEL_NICENESS) -> int:
    """Lower the priority of the threads in `before` (nice + `niceness`), so the ones started
    since (the camera's capture thread) run first on a shared core; how many were lowered.
    Raising niceness needs no privilege."""
    lowered = 0
    for tid in before & thread_ids():
        try:
            os.setpriority(os.PRIO_PROCESS, tid, os.getpriority(os.PRIO_PROCESS, tid) + niceness)
            lowered += 1
        except (ProcessLookupError, PermissionError, OSError):
            pass
    return lowered
