"""Timed joint-space playback for the simulated arm: straight segments played one after another.

A controller (MotoROS, and `MotorosEmulator`) plays trajectory points in order: the segment to
point k starts where and when the segment to point k-1 ended, or when point k arrived if that
is later (the arm then waited at rest). `TrajectoryPlayer` does the same, so a streamer that
times its points from its own decision clock sees them executed as timed. It is not
thread-safe: its owner holds a lock around every call.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass


@dataclass(frozen=True)
class JointSegment:
    """A straight joint-space move from `start` to `end` (rad), begun at `t0` (monotonic s),
    lasting `duration` s (> 0). Every joint moves at a constant speed and all arrive together.
    """

    start: tuple[float, ...]
    end: tuple[float, ...]
    t0: float
    duration: float

    def position_at(self, t: float) -> tuple[float, ...]:
        """Joint positions (rad) at time `t` (s): `start` before t0, `end` after the move."""
        s = min(max((t - self.t0) / self.duration, 0.0), 1.0)
        if s >= 1.0:
            return self.end
        return tuple(a + s * (b - a) for a, b in zip(self.start, self.end, strict=True))

    def velocity_at(self, t: float) -> tuple[float, ...]:
        """Joint velocities (rad/s) at time `t` (s): constant during the move, 0 outside."""
        if not self.t0 <= t < self.t0 + self.duration:
            return (0.0,) * len(self.end)
        return tuple((b - a) / self.duration for a, b in zip(self.start, self.end, strict=True))

    def done_at(self, t: float) -> bool:
        """True once the move has ended at time `t` (s)."""
        return t >= self.t0 + self.duration

    @property
    def t_end(self) -> float:
        """When the move ends (monotonic s)."""
        return self.t0 + self.duration


@dataclass(frozen=True)
class _Queued:
    end: tuple[float, ...]
    duration: float  # s
    arrival: float  # monotonic s


class TrajectoryPlayer:
    """The current segment, the timed points queued behind it, and the executed history."""

    def __init__(self, hold: tuple[float, ...], history: int = 4000) -> None:
        """`hold`: where the arm rests (rad); `history`: executed segments kept."""
        self.hold = tuple(hold)
        self.segment: JointSegment | None = None
        self._queue: deque[_Queued] = deque()
        self._idle_since = 0.0
        self._history: deque[JointSegment] = deque(maxlen=history)

    @property
    def queued(self) -> int:
        """Timed points accepted but not started yet."""
        return len(self._queue)

    @property
    def moving(self) -> bool:
        return self.segment is not None or bool(self._queue)

    def advance(self, t: float) -> None:
        """Finish segments that ended by `t` and start the queued ones due by then."""
        while True:
            if self.segment is not None:
                if not self.segment.done_at(t):
                    return
                self.hold, self._idle_since = self.segment.end, self.segment.t_end
                self.segment = None
            if not self._queue:
                return
            point = self._queue.popleft()
            start = max(point.arrival, self._idle_since)
            self._start(JointSegment(self.hold, point.end, start, point.duration))

    def position_at(self, t: float) -> tuple[float, ...]:
        """Positions (rad) at `t`, after advancing to it."""
        self.advance(t)
        return self.segment.position_at(t) if self.segment is not None else self.hold

    def sample(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], bool]:
        """Positions (rad), velocities (rad/s) and the in-motion flag at `t`."""
        positions = self.position_at(t)
        if self.segment is None or not self.segment.t0 <= t:
            return positions, (0.0,) * len(positions), self.moving
        return positions, self.segment.velocity_at(t), True

    def replace(self, end: tuple[float, ...], t: float, duration: float) -> None:
        """Drop what is queued and move from the position at `t` to `end` in `duration` s."""
        start = self.position_at(t)
        self._queue.clear()
        self._start(JointSegment(start, tuple(end), t, duration))

    def enqueue(self, end: tuple[float, ...], duration: float, arrival: float) -> None:
        """Play a move to `end` lasting `duration` s after what is queued, not before `arrival`."""
        self._queue.append(_Queued(tuple(end), duration, arrival))
        self.advance(arrival)

    def stop(self, t: float) -> None:
        """Rest where the arm is at `t`; drop the segment and the queue."""
        self.hold = self.position_at(t)
        self.segment = None
        self._queue.clear()
        self._idle_since = t

    def executed(self) -> list[JointSegment]:
        """Segments started so far, oldest first (one cut short by a stop or a replacement is
        followed by a segment that starts before its end)."""
        return list(self._history)

    def _start(self, segment: JointSegment) -> None:
        self.segment = segment
        self._history.append(segment)
