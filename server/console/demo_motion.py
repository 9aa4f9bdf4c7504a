"""Idle demo for the embedded default: the simulated arm sways between two poses and the hand
opens and closes, so a new user sees the live robot move. Only ever runs on simulated drivers;
it ends for good on an e-stop or a fault (the console stops it, and a halted driver refusing
its motion stops it too) and when teleoperation starts, and stopping it stops the arm."""

from __future__ import annotations

import logging
import threading
from collections.abc import Sequence

from drivers.arm.arm import ArmDriver, JointTarget
from drivers.errors import DriverError, MotionHaltedError
from drivers.hand.hand import HandDriver, PulseCommand

logger = logging.getLogger(__name__)

SWAY_RAD = (0.35, 0.15, 0.0, -0.25, 0.0, 0.2, 0.0)  # offsets from home, wire order S..T
HALF_CYCLE_S = 4.0
HAND_CLOSED = PulseCommand(1500, 1800, 1800, 1800, 1800, 600, 400)
HAND_OPEN = PulseCommand(0, 0, 0, 0, 0, 0, 0)


class DemoMotion:
    """Alternates the arm between `home` and home + SWAY_RAD and the hand between open and
    half closed every HALF_CYCLE_S, through the drivers, until stopped."""

    def __init__(self, arm: ArmDriver, hand: HandDriver, home: Sequence[float]) -> None:
        self._arm, self._hand = arm, hand
        self._poses = (tuple(home), tuple(h + d for h, d in zip(home, SWAY_RAD, strict=True)))
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="demo-motion", daemon=True)

    def start(self) -> None:
        self._thread.start()

    @property
    def running(self) -> bool:
        return self._thread.is_alive() and not self._stop.is_set()

    def stop(self) -> None:
        """End the demo and hold the arm where it is (no-op once stopped)."""
        if self._stop.is_set():
            return
        self._stop.set()
        if self._thread.is_alive() and self._thread is not threading.current_thread():
            self._thread.join(timeout=2.0)
        try:
            self._arm.stop()
        except DriverError as e:
            logger.warning("demo motion: arm stop failed: %s", e)
        logger.info("idle demo motion stopped")

    def _run(self) -> None:
        phase = 1
        while not self._stop.is_set():
            try:
                self._arm.send_joint_target(JointTarget(self._poses[phase]))
                self._hand.send_pulses(HAND_CLOSED if phase else HAND_OPEN)
            except MotionHaltedError:  # an e-stop or a fault: the demo is over
                logger.info("idle demo motion ends: the drivers are halted")
                return
            except DriverError as e:  # e.g. a limit: log and keep the console alive
                logger.warning("demo motion paused: %s", e)
            phase = 1 - phase
            self._stop.wait(HALF_CYCLE_S)
