"""Streams joint targets to MotoROS1 as one trajectory, point by point, over the motion link.

The first target of a trajectory enables motion (CHECK_MOTION_READY / START_TRAJ_MODE, if
`auto_enable`) and sends sequence 0 at the current position. Each point carries its trajectory
time and backward finite-difference velocities; BUSY replies (the controller's queue is full)
are retried every `busy_retry_delay` s, but never past the target's `deadline` nor
`busy_timeout`, and never once the arm is stopped or halted.
"""

from __future__ import annotations

import logging
import math
import struct
import threading
import time
from collections.abc import Callable

from drivers.arm.arm import JointTarget
from drivers.arm.limit_checks import check_positions, check_velocities
from drivers.arm.motoros_config import LinkCounters, MotorosConfig
from drivers.arm.motoros_link import MotionLink
from drivers.arm.motoros_protocol import (
    Command,
    JointTrajPtFull,
    Result,
    ValidFields,
    describe_result,
)
from drivers.arm.motoros_state import StateReader
from drivers.errors import DriverError, MotionHaltedError, TargetExpiredError

logger = logging.getLogger(__name__)

_POINT_FIELDS = ValidFields.TIME | ValidFields.POSITION | ValidFields.VELOCITY
_F32 = struct.Struct("<f")


def f32(x: float) -> float:
    """`x` rounded to the float32 the wire carries."""
    return float(_F32.unpack(_F32.pack(x))[0])


class TrajectoryStreamer:
    """The trajectory in progress on one control group: its sequence, time and last point."""

    def __init__(
        self,
        config: MotorosConfig,
        link: MotionLink,
        state: StateReader,
        counters: LinkCounters,
        halted: Callable[[], bool],
    ) -> None:
        self.config, self.link, self.state = config, link, state
        self._counters, self._halted = counters, halted
        self._abort = threading.Event()  # wakes a BUSY wait: stop() or halt() requested
        self.active = False
        self._seq = 0
        self._last_time = 0.0
        self._last_positions: tuple[float, ...] = ()

    @property
    def trajectory_time(self) -> float:
        """Trajectory time in s of the last point accepted (0 before the first)."""
        return self._last_time if self.active and self.link.fault is None else 0.0

    def reset(self) -> None:
        """Forget the trajectory (the controller has ended it)."""
        self.active = False

    # -- sending ---------------------------------------------------------------------------

    def send(self, target: JointTarget) -> None:
        cfg, limits = self.config, self.config.limits
        check_positions(limits, target.positions)
        tfs = target.time_from_start
        if tfs is not None and not math.isfinite(tfs):
            raise DriverError(f"time_from_start {tfs} is not finite")
        q = target.positions
        with self.link.lock:
            self._check_sendable(target.deadline, "arm target")
            self.link.check()
            state = self.state.check_fresh()
            if not self.active or self.link.fault is not None:
                self._start_trajectory(target.deadline)
            last_t, last_q = self._last_time, self._last_positions
            if tfs is None:
                tfs = last_t + max(
                    cfg.min_segment_time, limits.min_duration(last_q, q) / cfg.velocity_scale
                )
            if not f32(tfs) > f32(last_t):
                raise DriverError(
                    f"time_from_start {tfs} s must be after the previous point's {last_t} s"
                )
            if tfs > cfg.max_trajectory_time:
                raise DriverError(
                    f"trajectory time {tfs:.0f} s exceeds {cfg.max_trajectory_time:.0f} s: "
                    f"call stop() to start a new trajectory"
                )
            dt = f32(tfs) - f32(last_t)
            velocities = tuple((b - a) / dt for a, b in zip(last_q, q, strict=True))
            check_velocities(limits, velocities, what=f"target reached in {dt:.3f} s")
            point = JointTrajPtFull(
                group_no=cfg.group,
                sequence=self._seq + 1,
                valid_fields=_POINT_FIELDS,
                time=tfs,
                positions=q,
                velocities=velocities,
            )
            self._send_point(point, target.deadline)
            self._seq, self._last_time, self._last_positions = point.sequence, tfs, q
            logger.debug(
                "point %d at %.3f s sent (feedback age %.1f ms)",
                point.sequence,
                tfs,
                (time.monotonic() - state.stamp) * 1e3,
            )

    def _check_sendable(self, deadline: float | None, what: str) -> None:
        if self._halted():
            raise MotionHaltedError(f"arm is halted (e-stop): {what} refused until resume()")
        if deadline is not None and not time.monotonic() <= deadline:
            self._counters.add("points_expired")
            late = (time.monotonic() - deadline) * 1e3
            raise TargetExpiredError(f"{what} expired {late:.1f} ms ago: dropped, not sent")

    def _send_point(self, point: JointTrajPtFull, deadline: float | None) -> None:
        cfg = self.config
        busy_deadline = time.monotonic() + cfg.busy_timeout
        while True:
            self._check_sendable(deadline, f"point {point.sequence}")
            reply = self.link.request(point)
            if reply.result == Result.SUCCESS:
                self._counters.add("points_sent")
                return
            if reply.result != Result.BUSY:
                self.active = False
                why = describe_result(reply.result, reply.subcode)
                raise DriverError(f"point {point.sequence} refused: {why}")
            self._counters.add("busy_retries")
            if time.monotonic() > busy_deadline:
                raise DriverError(f"point {point.sequence} still BUSY after {cfg.busy_timeout} s")
            delay = cfg.busy_retry_delay
            if deadline is not None:
                delay = min(delay, max(0.0, deadline - time.monotonic()))
            if self._abort.wait(delay):
                self._check_sendable(None, f"point {point.sequence}")
                raise DriverError(f"point {point.sequence} abandoned: stop() requested")
            self.state.check_fresh()

    def _start_trajectory(self, deadline: float | None) -> None:
        if self.config.auto_enable:
            self.enable()
        elif self.link.command(Command.CHECK_MOTION_READY).result != Result.SUCCESS:
            raise DriverError("controller not ready for motion: call enable()")
        state = self.state.wait_settled(time.monotonic())
        start = JointTrajPtFull(
            group_no=self.config.group,
            sequence=0,
            valid_fields=_POINT_FIELDS,
            time=0.0,
            positions=state.positions,
            velocities=(0.0,) * self.config.joint_count,
        )
        self._send_point(start, None)  # no motion: the current position
        self.active = True
        self._seq, self._last_time, self._last_positions = 0, 0.0, state.positions
        logger.info("trajectory started at the current position")

    # -- control ---------------------------------------------------------------------------

    def enable(self) -> None:
        """Make the controller ready for motion (START_TRAJ_MODE also switches servos on)."""
        with self.link.lock:
            if self.link.command(Command.CHECK_MOTION_READY).result == Result.SUCCESS:
                return
            reply = self.link.command(Command.START_TRAJ_MODE)
            if reply.result != Result.SUCCESS:
                raise DriverError(
                    f"START_TRAJ_MODE refused: {describe_result(reply.result, reply.subcode)}"
                )
            logger.info("MotoROS trajectory mode started")

    def stop(self) -> None:
        """STOP_MOTION now (after an exchange in flight); a BUSY wait is abandoned."""
        self._abort.set()
        try:
            with self.link.lock:
                self.active = False
                if self.link.fault is not None:
                    logger.warning(
                        "stop: motion link faulted (%s); its closed socket stops MotoROS motion",
                        self.link.fault,
                    )
                    return
                if not self.link.is_open:
                    return
                reply = self.link.command(Command.STOP_MOTION)
                if reply.result != Result.SUCCESS:
                    raise DriverError(
                        f"STOP_MOTION refused: {describe_result(reply.result, reply.subcode)}"
                    )
        finally:
            if not self._halted():
                self._abort.clear()

    def wake(self) -> None:
        """Abandon a BUSY wait now (the caller then stops the arm)."""
        self._abort.set()

    def clear_abort(self) -> None:
        self._abort.clear()
