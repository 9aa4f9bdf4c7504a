"""What the simulated arm and hand share: a model in a private PyBullet DIRECT client, stepped by
a thread of its own, with the connect / shutdown life cycle and the wait for a fresh state."""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path
from typing import Generic, Protocol, TypeVar

from drivers.errors import DriverError
from sim.physics_scene import pybullet  # imported there with its C banner silenced

logger = logging.getLogger(__name__)


class Stamped(Protocol):
    @property
    def stamp(self) -> float: ...


StateT = TypeVar("StateT", bound=Stamped)


class SimModelThread(Generic[StateT]):
    """The thread half of a simulated device. The device sets `_what` ("sim arm"), calls
    `_init_model_thread()` in its constructor, `_start_model_thread(path, timeout)` in
    `connect()` and `_shutdown()` when it is done; it implements `_serve(client, body)`, which
    steps the loaded model until `_stop` is set, publishing states under `_cond` and setting
    `_ready` after the first one."""

    _what: str
    _cond: threading.Condition
    _state: StateT | None

    def _init_model_thread(self) -> None:
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._ready = threading.Event()
        self._error: BaseException | None = None

    @property
    def is_connected(self) -> bool:
        return (
            self._thread is not None
            and self._thread.is_alive()
            and self._ready.is_set()
            and self._error is None
        )

    def _start_model_thread(self, path: Path, timeout: float) -> None:
        """Start the thread on the model at `path`; DriverError if it is not stepping within
        `timeout` s (the thread is then stopped again)."""
        self._shutdown()
        self._stop.clear()
        self._ready.clear()
        self._error = None
        name = self._what.replace(" ", "-")
        self._thread = threading.Thread(target=self._run, args=(path,), daemon=True, name=name)
        self._thread.start()
        if not self._ready.wait(timeout) or self._error is not None:
            error = self._error
            self._shutdown()
            raise DriverError(f"{self._what} failed to start with model {path}: {error}") from error

    def wait_for_state(self, after: float, timeout: float) -> StateT:
        """The first state stamped after `after` (monotonic s); DriverError after `timeout` s."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while self._state is None or self._state.stamp <= after:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or not self.is_connected:
                    raise DriverError(f"no {self._what} state within {timeout:.3f} s")
                self._cond.wait(min(remaining, 0.05))
            return self._state

    def _serve(self, client: int, body: int) -> None:
        """Step the loaded model (`body` in PyBullet client `client`) until `_stop` is set."""
        raise NotImplementedError

    def _run(self, path: Path) -> None:
        try:
            client = pybullet.connect(pybullet.DIRECT)
        except Exception as e:  # reported to connect()
            self._error = e
            self._ready.set()
            return
        try:
            body = pybullet.loadURDF(str(path), useFixedBase=True, physicsClientId=client)
            self._serve(client, body)
        except Exception as e:  # reported to connect(), or logged once running
            self._error = e
            if self._ready.is_set():
                logger.error("%s thread stopped: %s", self._what, e)
            self._ready.set()
        finally:
            pybullet.disconnect(physicsClientId=client)

    def _shutdown(self) -> None:
        self._stop.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join(timeout=2.0)
