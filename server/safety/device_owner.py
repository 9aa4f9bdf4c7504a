"""One user of the arm and hand at a time: teleoperation, a finger calibration, ... .

A user claims the devices before it first commands them and releases them when it ends; a claim
while another user holds them is refused with that user's name. The claim is checked and taken
under one lock, so two starts racing each other cannot both win (the check of one and the
action of the other used to sit under different locks).

The claim is also held across processes: while a user holds the devices, the data directory's
DEVICE_LOCK_FILE is locked (flock), and a command-line calibration started on the same data
directory (`DeviceOwner.in_data_dir(...).claim(...)`) is refused while a console holds it. The
idle demo is not a user: every claim stops it first (`on_claim`).
"""

from __future__ import annotations

import fcntl
import os
import threading
from collections.abc import Callable
from pathlib import Path
from typing import IO

from server.errors import ConsoleError

DEVICE_LOCK_FILE = "devices.lock"


class DeviceBusyError(ConsoleError):
    """Another user holds the arm and hand."""


class DeviceOwner:
    """Who drives the arm and hand now (None: nobody; the idle demo may run)."""

    def __init__(
        self, lock_path: Path | None = None, on_claim: Callable[[], None] = lambda: None
    ) -> None:
        """`lock_path`: the file locked while a user holds the devices (None: this process
        only); `on_claim()` runs on every successful claim before it returns (stops the demo)."""
        self._lock_path = lock_path
        self._on_claim = on_claim
        self._lock = threading.Lock()
        self._holder: str | None = None
        self._file: IO[str] | None = None

    @classmethod
    def in_data_dir(
        cls, data_dir: str | Path, on_claim: Callable[[], None] = lambda: None
    ) -> DeviceOwner:
        return cls(Path(data_dir) / DEVICE_LOCK_FILE, on_claim)

    @property
    def holder(self) -> str | None:
        with self._lock:
            return self._holder

    def claim(self, user: str) -> None:
        """Take the devices for `user` (again, if it holds them); DeviceBusyError naming the
        holder (in this process or another one on the data directory) if someone else does."""
        with self._lock:
            if self._holder == user:
                return
            if self._holder is not None:
                raise DeviceBusyError(f"{self._holder} is using the arm and hand")
            self._file = self._lock_file(user)
            self._holder = user
        self._on_claim()

    def release(self, user: str) -> None:
        """Give the devices back if `user` holds them (a no-op otherwise)."""
        with self._lock:
            if self._holder != user:
                return
            self._holder = None
            if self._file is not None:
                self._file.close()  # drops the flock
                self._file = None

    def _lock_file(self, user: str) -> IO[str] | None:
        if self._lock_path is None:
            return None
        try:
            file = open(self._lock_path, "a+", encoding="utf-8")  # noqa: SIM115 (kept open)
        except OSError as e:
            raise DeviceBusyError(f"cannot open the device lock {self._lock_path}: {e}") from e
        try:
            fcntl.flock(file.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            file.seek(0)
            other = file.read().strip() or "another process"
            file.close()
            raise DeviceBusyError(
                f"{other} is using the arm and hand on this data directory"
            ) from None
        file.seek(0)
        file.truncate()
        file.write(f"{user} (pid {os.getpid()})")
        file.flush()
        return file
