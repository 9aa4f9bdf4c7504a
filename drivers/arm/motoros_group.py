"""One control group's motion in the MotoROS1 emulator: the point hand-off and the increment queue.

As MotoROS1 (motoman_driver/MotoPlus/MotionServer.c) does: an accepted trajectory point waits
in a one-point slot (`hasDataToProcess`) for the background task that polls it every
interpolation period; the task turns it into per-period increments on the group's increment
queue (`Q_SIZE` entries), blocking while that queue is full, and frees the slot once the
point's last increment is queued. A point that arrives while the slot is taken gets BUSY. So a
stream of points is accepted within about one interpolation period each, as long as less than
`queue_size` periods of motion are queued ahead; the queue plays the points in order, each from
where the one before ended, never faster than the joint velocity limits.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from drivers.arm.trajectory_player import JointSegment
from sim.arm_limits import JointLimits

INTERPOLATION_PERIOD_S = 0.004
"""The controller's interpolation period (DX100, DX200, YRC1000: 4 ms)."""
QUEUE_SIZE = 200
"""MotoROS1's increment queue length (Q_SIZE), in interpolation periods."""


@dataclass
class GroupMotion:
    """Positions (rad), the point slot and the queued segments of one group."""

    positions: list[float]
    limits: JointLimits
    period: float = INTERPOLATION_PERIOD_S
    queue_size: int = QUEUE_SIZE
    velocities: list[float] = field(default_factory=list)
    started: bool = False  # sequence 0 accepted
    last_time: float = 0.0  # the last accepted point's time (s)
    # (end, duration, arrival): accepted, not yet taken by the queue task
    pending: tuple[tuple[float, ...], float, float] | None = None
    slot_free_at: float = -math.inf  # the taken point's last increment is queued by then
    queued: collections.deque[JointSegment] = field(default_factory=collections.deque)
    idle_since: float = 0.0
    executed: collections.deque[JointSegment] = field(
        default_factory=lambda: collections.deque(maxlen=20_000)
    )

    def __post_init__(self) -> None:
        if not self.velocities:
            self.velocities = [0.0] * len(self.positions)

    @property
    def moving(self) -> bool:
        return bool(self.queued) or self.pending is not None

    @property
    def points_in_queue(self) -> int:
        """Points accepted and not yet played to their end (the one in the slot included)."""
        return len(self.queued) + (self.pending is not None)

    def busy(self, now: float) -> bool:
        """The point slot is taken: a new point now gets BUSY."""
        self.advance(now)
        return self.pending is not None or now < self.slot_free_at

    def accept(self, end: Sequence[float], duration: float, now: float) -> None:
        """A point into the free slot (check `busy` first)."""
        self.pending = (tuple(end), duration, now)
        self.advance(now)

    def halt(self, now: float) -> None:
        """STOP_MOTION: the slot and the queue are cleared; the arm stays where it is."""
        self.advance(now)
        self.pending = None
        self.queued.clear()
        self.slot_free_at = -math.inf
        self.started = False
        self.idle_since = now
        self.velocities = [0.0] * len(self.positions)

    def advance(self, now: float) -> None:
        """Take the slot's point if the queue task has polled it, then play the queue to `now`."""
        self._take_pending(now)
        while self.queued and self.queued[0].done_at(now):
            done = self.queued.popleft()
            self.positions = list(done.end)
            self.idle_since = done.t0 + done.duration
        if not self.queued:
            self.velocities = [0.0] * len(self.positions)
            return
        segment = self.queued[0]
        self.positions = list(segment.position_at(now))
        self.velocities = list(segment.velocity_at(now))

    def _take_pending(self, now: float) -> None:
        if self.pending is None:
            return
        end, duration, arrival = self.pending
        taken = math.ceil(arrival / self.period) * self.period  # the task's next poll
        if now < taken:
            return
        self.pending = None
        last = self.queued[-1] if self.queued else None
        start = last.end if last is not None else tuple(self.positions)
        queue_end = last.t0 + last.duration if last is not None else self.idle_since
        duration = max(duration, self.limits.min_duration(start, end), 1e-6)
        segment = JointSegment(start, end, max(taken, queue_end), duration)
        self.queued.append(segment)
        self.executed.append(segment)
        # The task blocks while the queue is full: the slot frees once the segment's last
        # increment fits, `queue_size` periods before it is played.
        ends = segment.t0 + segment.duration
        self.slot_free_at = max(taken, ends - self.queue_size * self.period)
