"""The console's live-robot thread: at 20 Hz it moves the scene's robot to the drivers' state,
then lets the runtime guide onto the locked AT; every few cycles it refreshes the panels."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

logger = logging.getLogger(__name__)

ROBOT_UPDATE_HZ = 20.0
PANELS_EVERY = 5  # robot updates per refresh of the teleoperation panels (4 Hz)


class LiveRobotLoop:
    """Per cycle, under `lock`: `update(arm angles, pulses) -> vis_T_palm`
    and `after(vis_T_palm, pulses)`; every PANELS_EVERY cycles `refresh_panels()` outside it.
    A failing cycle is logged and the next one retries."""

    def __init__(
        self,
        arm: Any,
        hand: Any,
        update: Callable[[Sequence[float], Sequence[int]], NDArray[np.float64]],
        lock: threading.RLock,
        after: Callable[[NDArray[np.float64], tuple[int, ...]], None],
        refresh_panels: Callable[[], None],
    ) -> None:
        self._arm, self._hand = arm, hand
        self._update, self._lock = update, lock
        self._after, self._refresh_panels = after, refresh_panels
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="robot-view", daemon=True)
        self.updates = 0

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=2.0)

    def _run(self) -> None:
        period = 1.0 / ROBOT_UPDATE_HZ
        while not self._stop.is_set():
            started = time.monotonic()
            try:
                self.update_once()
            except Exception:  # the view must survive a driver hiccup; the next cycle retries
                logger.exception("robot view update failed")
            self._stop.wait(max(0.0, period - (time.monotonic() - started)))

    def update_once(self) -> None:
        arm_state, hand_state = self._arm.read_state(), self._hand.read_state()
        pulses = tuple(int(p) for p in hand_state.pulses)
        with self._lock:
            vis_T_palm = self._update(arm_state.positions, pulses)
            self.updates += 1
            self._after(vis_T_palm, pulses)
        if self.updates % PANELS_EVERY == 0:  # their own state, not the scene's: outside the lock
            self._refresh_panels()
