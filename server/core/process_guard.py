"""Ties the server's child processes to its life: parent-death signals, process groups, /proc.

Linux only where it says so (prctl, /proc); elsewhere the functions degrade to no-ops and the
children fall back on polling their parent's pid.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import sys
import threading
from collections.abc import Callable, Iterable
from pathlib import Path

logger = logging.getLogger(__name__)

PR_SET_PDEATHSIG = 1
EXIT_PARENT_GONE = 75  # EX_TEMPFAIL: the server went away; nothing of the child's work is kept
PARENT_POLL_S = 0.5
_PROC = Path("/proc")


def set_parent_death_signal(sig: int) -> bool:
    """Ask the kernel to send `sig` to this process when the thread that started it exits
    (prctl PR_SET_PDEATHSIG, Linux). False where that is unavailable."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def die_with_parent(parent_pid: int) -> None:
    """For a child without children of its own: SIGKILL when the parent dies; exit at once if it
    already has (it died before the signal was armed)."""
    set_parent_death_signal(signal.SIGKILL)
    if os.getppid() != parent_pid:
        os._exit(EXIT_PARENT_GONE)


def lead_group_tied_to(parent_pid: int, spare: Callable[[], Iterable[int]] = tuple) -> None:
    """Make this process the leader of a new process group that ends with the parent.

    Everything it starts (a forkserver, its pool workers, a resource tracker) inherits the group.
    When the parent dies (SIGTERM from the kernel, or a watchdog that sees the parent pid change)
    or this process gets SIGTERM, every member of the group but `spare()` (pids left to exit by
    themselves, e.g. multiprocessing's resource tracker, which then cleans up) gets SIGKILL and
    this process exits.
    """
    os.setpgid(0, 0)

    def end_group(*_: object) -> None:
        kill_group(os.getpgid(0), spare={os.getpid(), *spare()})
        os._exit(EXIT_PARENT_GONE)

    signal.signal(signal.SIGTERM, end_group)
    set_parent_death_signal(signal.SIGTERM)
    if os.getppid() != parent_pid:
        end_group()

    def watch() -> None:  # also where prctl is missing, or the signal's handler is held up
        while os.getppid() == parent_pid:
            threading.Event().wait(PARENT_POLL_S)
        end_group()

    threading.Thread(target=watch, name="parent-watch", daemon=True).start()


def _stat_fields(pid: int) -> list[str] | None:
    """Fields 3.. of /proc/<pid>/stat (state, ppid, pgrp, ...), or None if there is no such
    process (or it is a zombie)."""
    try:
        text = (_PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    fields = text[text.rfind(")") + 2 :].split()
    if not fields or fields[0] in ("Z", "X"):
        return None
    return fields


def start_ticks(pid: int) -> int | None:
    """When the process started (clock ticks after boot): with the pid it names one process,
    even after the pid is reused. None if it is not running."""
    fields = _stat_fields(pid)
    return int(fields[19]) if fields else None


def is_running(pid: int) -> bool:
    """Whether `pid` is a live process (a zombie is not)."""
    if sys.platform.startswith("linux"):
        return _stat_fields(pid) is not None
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def group_members(pgid: int) -> list[int]:
    """Live processes whose process group is `pgid` (Linux /proc scan)."""
    members = []
    for entry in _PROC.iterdir() if _PROC.is_dir() else ():
        if entry.name.isdigit():
            fields = _stat_fields(int(entry.name))
            if fields is not None and int(fields[2]) == pgid:
                members.append(int(entry.name))
    return members


def kill_group(pgid: int, spare: Iterable[int] = (), sig: int = signal.SIGKILL) -> list[int]:
    """Send `sig` to every member of process group `pgid` except `spare`; returns their pids."""
    spared = set(spare)
    members = [pid for pid in group_members(pgid) if pid not in spared]
    if not _PROC.is_dir() and not spared:  # no /proc: the whole group at once
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            return []
        return [pgid]
    for pid in members:
        try:
            os.kill(pid, sig)
        except ProcessLookupError:
            pass
    return members


__all__ = [
    "EXIT_PARENT_GONE",
    "die_with_parent",
    "group_members",
    "is_running",
    "kill_group",
    "lead_group_tied_to",
    "set_parent_death_signal",
    "start_ticks",
]
