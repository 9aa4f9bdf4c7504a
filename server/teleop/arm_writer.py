"""Arm commands off the control cycle: a short queue and one thread that talks to the arm.

An arm driver call can take a while (MotoROS answers BUSY while its point queue is full), and
the glove -> hand path must not wait for it. The cycle `submit`s each approved setpoint; the
writer sends them in order, each as one trajectory point. A step that cannot reach the arm
(its input went stale on the way, the queue overflowed, the arm ran out of points) ends the
motion: later steps of it are dropped and the limiter restarts from rest, so no point ever
covers two limiter steps and the arm never executes a velocity change the limiter did not
allow.

Timing: each point's `time_from_start` follows the safety limiter's own clock
(`SafetyState.motion_time`, the time it integrated between the decisions), so the arm executes
exactly the velocities the limiter allowed. When the arm starts following (a new
`motion_epoch`), the writer first sends a point at the start position `lead` s later: the arm
waits there while the next decisions arrive, so consecutive segments abut instead of the arm
stopping between points. If the arm ran out of points anyway (a decision came later than the
arm needed it), the point is dropped and `on_restart()` asks the loop to restart the limiter
from rest, so the arm never resumes faster than the limiter knows.

Staleness: a setpoint whose input is older than `max_input_age` when the writer gets to it is
dropped and counted; otherwise it goes to the driver with that age as its deadline, which the
driver checks before each transmission (BUSY retries included).

`halt()` (every hold) drops the pending setpoint and stops the arm after a send in flight;
`emergency_halt()` (e-stop, fault) halts the driver first, which abandons a BUSY wait at once,
then drops the pending setpoint: nothing approved before either is sent after it.
"""

from __future__ import annotations

import logging
import threading
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

from drivers.arm.arm import ArmDriver, JointTarget
from drivers.errors import DriverError, MotionHaltedError, TargetExpiredError

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class ArmSetpoint:
    """One approved arm command: joints (rad), the limiter clock it was decided at, the stamps
    of the inputs it was built from (monotonic s) and the stage timings for the latency log."""

    q: tuple[float, ...]
    decided_at: float
    input_stamp: float | None  # oldest input of the deciding cycle: the staleness reference
    motion_time: float = 0.0  # s, SafetyState.motion_time of the decision
    motion_epoch: int = 0  # SafetyState.motion_epoch of the decision
    origin: tuple[float, ...] | None = None  # rad, where the epoch started
    camera_stamp: float | None = None  # the camera frame's stamp (latency log)
    timings: dict[str, float] = field(default_factory=dict)


@dataclass
class ArmWriterStats:
    """What the writer did with the setpoints it got."""

    sent: int = 0
    superseded: int = 0  # pushed out of a full queue
    expired: int = 0  # input too old when its turn came, or its deadline passed in the driver
    starved: int = 0  # the arm had run out of points: dropped, limiter restarted
    refused: int = 0  # the driver refused it (a fault) or was halted


class ArmWriter:
    """Sends setpoints to `arm` on its own thread; reports each write or failure."""

    def __init__(
        self,
        arm: ArmDriver,
        on_written: Callable[[ArmSetpoint, float, float, float], None],
        on_error: Callable[[str], None],
        clock: Callable[[], float] = time.monotonic,
        *,
        max_input_age: float = 0.1,
        lead: float = 0.05,
        on_restart: Callable[[], None] = lambda: None,
        starve_margin: float = 0.005,
    ) -> None:
        """on_written(setpoint, write_seconds, sent_at, written_at); on_error(message);
        `lead` (s): how long the arm waits at the start of each epoch (see above);
        `starve_margin` (s): a continuing point must be transmitted at least this long before
        the arm plays out the previous one."""
        self.arm = arm
        self._on_written, self._on_error, self._clock = on_written, on_error, clock
        self._on_restart = on_restart
        self.max_input_age, self.lead, self.starve_margin = max_input_age, lead, starve_margin
        self._pending: deque[ArmSetpoint] = deque()
        self.max_queued = 4
        self._wake = threading.Condition()
        self._io = threading.Lock()
        self._running = False
        self._thread: threading.Thread | None = None
        self.stats = ArmWriterStats()
        # The trajectory as the writer streamed it (guarded by _io):
        self._epoch: int | None = None
        self._epoch_t0 = 0.0  # trajectory time at motion_time 0 of the epoch
        self._idle_at = -1.0  # when the arm will have played the last point sent (monotonic s)
        self._last_q: tuple[float, ...] | None = None
        self._seen_epoch = 0  # newest epoch of a setpoint the writer got
        self._min_epoch = 0  # setpoints of older epochs were approved before a stop: dropped

    # -- life cycle ---------------------------------------------------------------------------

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

    # -- the cycle's side -------------------------------------------------------------------

    def submit(self, setpoint: ArmSetpoint) -> None:
        with self._wake:
            self._pending.append(setpoint)
            if len(self._pending) > self.max_queued:
                lost = self._pending.popleft()
                self.stats.superseded += 1
                self._break_epoch(lost.motion_epoch)
            self._wake.notify()

    def _break_epoch(self, epoch: int) -> None:
        """A step of `epoch` will never reach the arm: its later steps are dropped too (each
        would cover two steps) and the limiter restarts from rest."""
        with self._wake:
            if epoch < self._min_epoch:
                return
            self._min_epoch = epoch + 1
        self._on_restart()

    def halt(self) -> None:
        """A hold: drop the pending setpoint and stop the arm (after any send in flight)."""
        error = None
        with self._io:
            with self._wake:
                self._pending.clear()
            self._forget_epoch()
            try:
                self.arm.stop()
            except DriverError as e:
                error = f"arm stop failed: {e}"
        if error is not None:
            self._on_error(error)

    def emergency_halt(self) -> None:
        """An e-stop or fault: halt the driver now (it refuses every target until resumed),
        then drop the pending setpoint."""
        with self._wake:
            self._pending.clear()
        try:
            self.arm.halt()
        except DriverError as e:
            logger.error("arm halt failed: %s", e)
        with self._io:
            with self._wake:
                self._pending.clear()
            self._forget_epoch()

    def _forget_epoch(self) -> None:
        """After a stop the arm rests where it stopped: the epoch in progress is over, and a
        setpoint of it (or older) would continue from where the arm no longer is."""
        with self._wake:
            self._min_epoch = max(self._min_epoch, self._seen_epoch + 1)
            self._last_q = None
        self._epoch = None

    def resume_point(self) -> tuple[float, ...] | None:
        """Where the arm comes to rest: the last point sent while its trajectory is active
        (None after a stop: then it rests at its measured joints)."""
        with self._wake:
            q = self._last_q
        return q if q is not None and self.arm.trajectory_time > 0.0 else None

    # -- the writer thread ------------------------------------------------------------------

    def _run(self) -> None:
        while True:
            with self._wake:
                while self._running and not self._pending:
                    self._wake.wait()
                if not self._running:
                    return
            with self._io:
                with self._wake:
                    setpoint = self._pending.popleft() if self._pending else None
                if setpoint is None:
                    continue  # halted meanwhile
                outcome = self._write(setpoint)
            # Reported without the I/O lock: a fault engages the latch, whose listeners halt
            # this writer (emergency_halt takes that lock).
            if isinstance(outcome, str):
                self._on_error(outcome)
            elif outcome is not None:
                self._on_written(*outcome)

    def _write(self, setpoint: ArmSetpoint) -> tuple | str | None:
        """Send `setpoint`; (on_written arguments), an error message, or None if dropped."""
        now = self._clock()
        self._seen_epoch = max(self._seen_epoch, setpoint.motion_epoch)
        with self._wake:
            ended = setpoint.motion_epoch < self._min_epoch
        if ended:
            return None  # its motion ended: the limiter restarts from where the arm stops
        deadline = None
        if setpoint.input_stamp is not None:
            deadline = setpoint.input_stamp + self.max_input_age
            if not now <= deadline:
                self._expired(setpoint, now)
                return None
        starting = setpoint.motion_epoch != self._epoch or self.arm.trajectory_time <= 0.0
        # A point continuing the trajectory must reach the arm before it has played the last
        # one (else it would start from rest at the limited velocity): that is its deadline too,
        # checked by the driver right before it transmits.
        idle_deadline = None if starting else self._idle_at - self.starve_margin
        if idle_deadline is not None and now > idle_deadline:
            return self._starved(now)
        point_deadline = deadline
        if idle_deadline is not None:
            point_deadline = idle_deadline if deadline is None else min(deadline, idle_deadline)
        started = time.perf_counter()
        sent_at = now
        try:
            if starting:
                self._start_epoch(setpoint, deadline)
            tfs = self._epoch_t0 + setpoint.motion_time
            self._send(JointTarget(setpoint.q, tfs, point_deadline))
        except TargetExpiredError:
            late = self._clock()
            if (
                idle_deadline is not None
                and late > idle_deadline
                and point_deadline == idle_deadline
            ):
                return self._starved(late)
            self._expired(setpoint, late)
            return None
        except (DriverError, ValueError) as e:
            self.stats.refused += 1
            return None if isinstance(e, MotionHaltedError) else f"arm command refused: {e}"
        self.stats.sent += 1
        return setpoint, time.perf_counter() - started, sent_at, self._clock()

    def _starved(self, now: float) -> None:
        """The arm has (or would have) played every point sent: drop this one and have the
        limiter restart from rest where the arm stops."""
        self.stats.starved += 1
        self._epoch = None  # the arm rests at the last point: resume_point() stays
        logger.warning(
            "arm out of points %.1f ms before this one could reach it: dropped, limiter restarted",
            (now - self._idle_at + self.starve_margin) * 1e3,
        )
        self._break_epoch(self._seen_epoch)
        return None

    def _start_epoch(self, setpoint: ArmSetpoint, deadline: float | None) -> None:
        """Wait `lead` s at the epoch's start position, after what the arm still plays."""
        origin = setpoint.origin or setpoint.q
        base = self.arm.trajectory_time
        self._send(JointTarget(origin, base + self.lead, deadline))
        self._epoch, self._epoch_t0 = setpoint.motion_epoch, base + self.lead

    def _send(self, target: JointTarget) -> None:
        before = self.arm.trajectory_time
        self.arm.send_joint_target(target)
        duration = self.arm.trajectory_time - before
        now = self._clock()
        self._idle_at = (self._idle_at if self._idle_at > now else now) + max(duration, 0.0)
        with self._wake:
            self._last_q = target.positions

    def _expired(self, setpoint: ArmSetpoint, now: float) -> None:
        self.stats.expired += 1
        self._break_epoch(setpoint.motion_epoch)
        age = now - (setpoint.input_stamp or now)
        logger.debug("arm setpoint dropped: input %.1f ms old at write", age * 1e3)
