"""Arm commands off the control cycle: a latest-wins mailbox and one thread that talks to the arm.

An arm driver call can take a while (MotoROS answers BUSY while its point queue is full), and
the glove -> hand path must not wait for it. The cycle `submit`s each approved setpoint; the
writer sends the newest one and drops any it never got to (a newer setpoint supersedes them;
each consecutive pair still respects the safety layer's velocity limit). `halt()` drops the
pending setpoint and stops the arm, after an in-flight send finishes, so nothing approved
before a Hold is sent after it.

Trajectory timing is the driver's: each point gets the shortest segment its joint velocity
limits allow (MotoROS and the sim arm: at least 20 ms). Points come once per wrist
observation (~33 ms at 30 Hz) and the safety layer bounds each step to what its velocity limit
allows in that time, so a segment ends before the next point arrives and the controller never
queues points ahead of the operator.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from drivers.arm.arm import ArmDriver, JointTarget
from drivers.errors import DriverError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ArmSetpoint:
    """One approved arm command and where it came from (for the latency log)."""

    q: tuple[float, ...]
    decided_at: float
    input_stamp: float | None  # the camera frame's stamp when a new wrist target made it
    timings: dict[str, float] = field(default_factory=dict)


class ArmWriter:
    """Sends setpoints to `arm` on its own thread; reports each write or failure."""

    def __init__(
        self,
        arm: ArmDriver,
        on_written: Callable[[ArmSetpoint, float, float], None],
        on_error: Callable[[str], None],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        """on_written(setpoint, write_seconds, written_at); on_error(message)."""
        self.arm = arm
        self._on_written, self._on_error, self._clock = on_written, on_error, clock
        self._pending: ArmSetpoint | None = None
        self._wake = threading.Condition()
        self._io = threading.Lock()
        self._running = False
        self._thread: threading.Thread | None = None
        self.dropped = 0

    def start(self) -> None:
        self._running = True
        self._thread = threading.Thread(target=self._run, name="teleop-arm-writer", daemon=True)
        self._thread.start()

    def close(self) -> None:
        with self._wake:
            self._running = False
            self._wake.notify_all()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None

    def submit(self, setpoint: ArmSetpoint) -> None:
        with self._wake:
            if self._pending is not None:
                self.dropped += 1
            self._pending = setpoint
            self._wake.notify()

    def halt(self) -> None:
        """Drop the pending setpoint and stop the arm (after any send in flight)."""
        error = None
        with self._io:
            with self._wake:
                self._pending = None
            try:
                self.arm.stop()
            except DriverError as e:
                error = f"arm stop failed: {e}"
        if error is not None:
            self._on_error(error)

    def _run(self) -> None:
        while True:
            with self._wake:
                while self._running and self._pending is None:
                    self._wake.wait()
                if not self._running:
                    return
            error = None
            with self._io:
                with self._wake:
                    setpoint, self._pending = self._pending, None
                if setpoint is None:
                    continue  # halted meanwhile
                started = time.perf_counter()
                try:
                    self.arm.send_joint_target(JointTarget(setpoint.q))
                except (DriverError, ValueError) as e:
                    error = f"arm command refused: {e}"
                seconds = time.perf_counter() - started
            if error is not None:
                self._on_error(error)
            else:
                self._on_written(setpoint, seconds, self._clock())
