"""The console's motion latch: e-stop and driver faults, kept across loops and restarts.

One `MotionLatch` per console. Pressing the e-stop or reporting a driver fault latches it;
only an explicit re-arm (e-stop) and fault clear (fault) release it, each refused while the
deadman is held, so releasing never starts motion by itself. Teleoperation loops read it on
every cycle and report their faults to it; they never own it. Every change is written to a
pre-sized file in the data directory, in place and fsynced (server/safety/latch_file.py), before it
is announced, so a server that went down latched comes up latched. A file that cannot be read
latches a fault naming why (fail safe). A change that cannot be stored still takes effect in
memory (an e-stop always latches) and is reported: `persist_error` says why, every console
shows it, and re-arm, fault clear and starting are refused until the latch is stored again.

The transitions are pure functions of `LatchState` (`press_estop`, `report_fault`, `rearm`,
`clear_fault`); `MotionLatch` serialises them, persists and notifies.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from server.errors import ConsoleError
from server.safety.latch_file import LatchFile as StoredFile

logger = logging.getLogger(__name__)

LATCH_FILE = "motion_latch.json"
MAX_FAULT_LOG = 200
"""Fault messages kept in the state (the newest); `fault_count` counts them all."""


class LatchError(ConsoleError):
    """A latch request was refused (the message says why and what to do)."""


@dataclass(frozen=True)
class LatchState:
    """The latch. Times are wall-clock (time.time(), s) so they survive a restart.

    `fault` is the first fault reported since the last clear; `faults` the newest messages
    reported (at most MAX_FAULT_LOG); the counts never decrease.
    """

    estop: bool = False
    estop_by: str | None = None
    fault: str | None = None
    faults: tuple[str, ...] = field(default=())
    estop_count: int = 0
    fault_count: int = 0
    changed_at: float = 0.0

    @property
    def engaged(self) -> bool:
        """True while motion is forbidden (e-stop or fault latched)."""
        return self.estop or self.fault is not None

    def reason(self) -> str | None:
        """Why motion is forbidden, for messages; None when released."""
        parts = []
        if self.estop:
            by = f" by {self.estop_by}" if self.estop_by else ""
            parts.append(f"e-stop latched{by} (release the enable switch, then re-arm)")
        if self.fault is not None:
            parts.append(f"driver fault latched: {self.fault} (clear the fault)")
        return "; ".join(parts) or None

    def as_dict(self) -> dict[str, Any]:
        return {**asdict(self), "faults": list(self.faults), "engaged": self.engaged}

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> LatchState:
        """Inverse of `as_dict`; ValueError if a field is missing or of the wrong type."""
        try:
            state = cls(
                estop=_typed(data["estop"], bool),
                estop_by=_optional_str(data["estop_by"]),
                fault=_optional_str(data["fault"]),
                faults=tuple(_typed(f, str) for f in data["faults"]),
                estop_count=_typed(data["estop_count"], int),
                fault_count=_typed(data["fault_count"], int),
                changed_at=float(data["changed_at"]),
            )
        except (KeyError, TypeError) as e:
            raise ValueError(f"latch record malformed: {e!r}") from e
        return state


def _typed(value: Any, kind: type) -> Any:
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise TypeError(f"{value!r} is not {kind.__name__}")
    return value


def _optional_str(value: Any) -> str | None:
    return None if value is None else _typed(value, str)


# -- pure transitions ----------------------------------------------------------------------


def press_estop(state: LatchState, by: str | None, now: float) -> LatchState:
    """Latch the e-stop (pressing it again only counts)."""
    return replace(
        state,
        estop=True,
        estop_by=by if not state.estop else state.estop_by,
        estop_count=state.estop_count + 1,
        changed_at=now,
    )


def report_fault(state: LatchState, message: str, now: float) -> LatchState:
    """Latch a driver fault; the first one since the last clear stays the shown reason."""
    message = str(message) or "unspecified driver fault"
    return replace(
        state,
        fault=state.fault if state.fault is not None else message,
        faults=(*state.faults, message)[-MAX_FAULT_LOG:],
        fault_count=state.fault_count + 1,
        changed_at=now,
    )


def rearm(state: LatchState, deadman_held: bool, now: float) -> tuple[LatchState, str | None]:
    """Release the e-stop; (state, None) or (unchanged state, why refused)."""
    if not state.estop:
        return state, None
    if deadman_held:
        return state, "re-arm refused: release the enable switch (deadman) first"
    return replace(state, estop=False, estop_by=None, changed_at=now), None


def clear_fault(state: LatchState, deadman_held: bool, now: float) -> tuple[LatchState, str | None]:
    """Release a driver fault; (state, None) or (unchanged state, why refused)."""
    if state.fault is None:
        return state, None
    if deadman_held:
        return state, "fault clear refused: release the enable switch (deadman) first"
    return replace(state, fault=None, faults=(), changed_at=now), None


# -- persistence -----------------------------------------------------------------------------


class LatchFile(StoredFile):
    """The latch on disk (server/safety/latch_file.py) as `LatchState`s."""

    def load(self) -> LatchState:
        """The stored state; released if there is no file; a latched fault if unreadable."""
        try:
            data = self.load_dict()
            return LatchState() if data is None else LatchState.from_dict(data)
        except (ValueError, TypeError, AttributeError) as e:
            logger.error("motion latch file %s unreadable (%s): starting latched", self.path, e)
            return report_fault(
                LatchState(), f"motion latch file {self.path} unreadable: {e}", time.time()
            )

    def save(self, state: LatchState) -> None:
        """Store `state` in place; OSError if the data directory cannot hold it."""
        self.save_dict(state.as_dict(), _drop_oldest_fault)


def _drop_oldest_fault(data: dict[str, Any]) -> dict[str, Any]:
    faults = data.get("faults") or []
    return {**data, "faults": faults[len(faults) // 2 :]} if faults else data


Listener = Callable[[LatchState], None]


class MotionLatch:
    """The console's latch: thread-safe transitions, persisted, announced to listeners.

    Listeners are called with the current state when the e-stop or the shown fault changes
    (and on `subscribe`; a further fault reported while one is latched is stored and counted
    but changes neither), serialised, so the last call always carries the newest state; they
    must be idempotent (halt the drivers while engaged, resume them when released). A listener
    that raises is logged; the others still run.
    """

    def __init__(self, file: LatchFile | None = None) -> None:
        """`file` None keeps the latch in memory only (tests, a stand-alone loop)."""
        self._file = file
        self._lock = threading.Lock()
        self._notify_lock = threading.RLock()
        self._state = file.load() if file is not None else LatchState()
        self._listeners: list[Listener] = []
        self._changes = threading.Condition(self._lock)
        self._version = 0
        self._persist_error: str | None = None
        with self._lock:
            self._store_locked(self._state)  # sizes the file now, while the disk has room
        if self._state.engaged:
            logger.warning("motion latch restored engaged: %s", self._state.reason())

    @classmethod
    def in_data_dir(cls, data_dir: str | Path) -> MotionLatch:
        """The latch stored as LATCH_FILE in `data_dir`."""
        return cls(LatchFile(Path(data_dir) / LATCH_FILE))

    @property
    def state(self) -> LatchState:
        with self._lock:
            return self._state

    @property
    def engaged(self) -> bool:
        return self.state.engaged

    @property
    def persist_error(self) -> str | None:
        """Why the newest state is not stored (None: it is)."""
        with self._lock:
            return self._persist_error

    def as_dict(self) -> dict[str, Any]:
        """The state with `stored` and `persist_error`, for the API and the consoles."""
        with self._lock:
            state, error = self._state, self._persist_error
        return {**state.as_dict(), "stored": error is None, "persist_error": error}

    def _store_locked(self, state: LatchState) -> bool:
        if self._file is None:
            return True
        try:
            self._file.save(state)
        except OSError as e:  # never lose the latch in memory because of the disk
            self._persist_error = f"the motion latch cannot be stored in {self._file.path}: {e}"
            logger.error("%s", self._persist_error)
            return False
        if self._persist_error is not None:
            logger.info("motion latch stored again in %s", self._file.path)
        self._persist_error = None
        return True

    @property
    def version(self) -> int:
        """Counts changes since this object was built."""
        with self._lock:
            return self._version

    def subscribe(self, listener: Listener) -> None:
        """Call `listener(state)` now and after every change."""
        with self._notify_lock:
            self._listeners.append(listener)
            self._call(listener, self.state)

    def unsubscribe(self, listener: Listener) -> None:
        with self._notify_lock:
            if listener in self._listeners:
                self._listeners.remove(listener)

    def press_estop(self, by: str | None = None) -> LatchState:
        """Latch the e-stop now (always accepted)."""
        state = self._change(lambda s, now: (press_estop(s, by, now), None))
        logger.warning("e-stop pressed%s", f" by {by}" if by else "")
        return state

    def report_fault(self, message: str) -> LatchState:
        """Latch a driver fault now (always accepted; every report is counted)."""
        state = self._change(lambda s, now: (report_fault(s, message, now), None))
        logger.error("driver fault latched: %s", message)
        return state

    def rearm(self, deadman_held: bool) -> LatchState:
        """Release the e-stop; LatchError if refused (deadman held, latch not storable)."""
        return self._change(lambda s, now: rearm(s, deadman_held, now), release=True)

    def clear_fault(self, deadman_held: bool) -> LatchState:
        """Release a driver fault; LatchError if refused (deadman held, latch not storable)."""
        return self._change(lambda s, now: clear_fault(s, deadman_held, now), release=True)

    def storable_reason(self) -> str | None:
        """Why motion may not start because the latch cannot be stored (it retries), or None."""
        with self._lock:
            if self._persist_error is not None:
                self._store_locked(self._state)
            return self._persist_error

    def wait_for_change(self, version: int, timeout: float) -> bool:
        """Block until `version` is out of date (True) or `timeout` s passed (False)."""
        with self._changes:
            return self._changes.wait_for(lambda: self._version != version, timeout)

    def _change(
        self,
        transition: Callable[[LatchState, float], tuple[LatchState, str | None]],
        release: bool = False,
    ) -> LatchState:
        """Apply `transition`; a `release` (re-arm, fault clear) is only done once stored."""
        with self._lock:
            new, refusal = transition(self._state, time.time())
            if refusal is not None:
                raise LatchError(refusal)
            if new == self._state:
                return new
            if not self._store_locked(new) and release:
                raise LatchError(f"refused: {self._persist_error} (free space, then retry)")
            announce = (new.estop, new.fault) != (self._state.estop, self._state.fault)
            self._state = new
            self._version += 1
            self._changes.notify_all()
        if announce:
            self._notify()
        return new

    def _notify(self) -> None:
        with self._notify_lock:
            state = self.state  # the newest, whoever changed it last
            for listener in list(self._listeners):
                self._call(listener, state)

    @staticmethod
    def _call(listener: Listener, state: LatchState) -> None:
        try:
            listener(state)
        except Exception:  # one listener failing must not keep the others from halting
            logger.exception("motion latch listener failed")
