"""Abstract arm driver, its state and target types, and per-joint limits."""

from __future__ import annotations

import abc
import math
from collections.abc import Sequence
from dataclasses import dataclass

from drivers.device import MotionDevice
from drivers.errors import DriverError


@dataclass(frozen=True)
class JointLimits:
    """Per-joint limits, in the arm's wire order.

    `lower`/`upper`: position limits in rad; `velocity`: maximum speed in rad/s (> 0);
    `names`: joint names (e.g. "S", "L", ...), used in error messages.
    """

    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    velocity: tuple[float, ...]

    def __post_init__(self) -> None:
        n = len(self.names)
        for field in ("lower", "upper", "velocity"):
            values = tuple(float(v) for v in getattr(self, field))
            if len(values) != n:
                raise ValueError(f"JointLimits.{field} has {len(values)} values, expected {n}")
            if not all(math.isfinite(v) for v in values):
                raise ValueError(f"JointLimits.{field} must be finite, got {values}")
            object.__setattr__(self, field, values)
        for name, lo, hi, v in zip(self.names, self.lower, self.upper, self.velocity, strict=True):
            if not lo < hi:
                raise ValueError(f"joint {name}: lower limit {lo} rad is not below upper {hi} rad")
            if not v > 0.0:
                raise ValueError(f"joint {name}: velocity limit {v} rad/s must be > 0")

    @property
    def joint_count(self) -> int:
        """Number of joints."""
        return len(self.names)

    def intersect(self, other: JointLimits) -> JointLimits:
        """The tighter of two limit sets, joint by joint (names from `self`)."""
        if other.joint_count != self.joint_count:
            raise ValueError(f"cannot intersect {self.joint_count} and {other.joint_count} joints")
        return JointLimits(
            names=self.names,
            lower=tuple(max(a, b) for a, b in zip(self.lower, other.lower, strict=True)),
            upper=tuple(min(a, b) for a, b in zip(self.upper, other.upper, strict=True)),
            velocity=tuple(min(a, b) for a, b in zip(self.velocity, other.velocity, strict=True)),
        )

    def check_positions(self, positions: Sequence[float], what: str = "target") -> None:
        """Raise DriverError unless `positions` (rad) are finite, one per joint, within limits."""
        if len(positions) != self.joint_count:
            raise DriverError(
                f"{what} has {len(positions)} joint positions, expected {self.joint_count} "
                f"({', '.join(self.names)})"
            )
        bad = []
        for name, q, lo, hi in zip(self.names, positions, self.lower, self.upper, strict=True):
            if not math.isfinite(q):
                bad.append(f"{name}={q} (not finite)")
            elif not lo <= q <= hi:
                bad.append(f"{name}={q:.4f} rad (accepted {lo:.4f}..{hi:.4f})")
        if bad:
            raise DriverError(f"{what} refused: {'; '.join(bad)}")

    def check_velocities(self, velocities: Sequence[float], what: str = "segment") -> None:
        """Raise DriverError unless every |velocity| (rad/s) is finite and within its limit."""
        bad = []
        for name, v, vmax in zip(self.names, velocities, self.velocity, strict=True):
            if not math.isfinite(v) or abs(v) > vmax:
                bad.append(f"{name}={v:.4f} rad/s (limit {vmax:.4f})")
        if bad:
            raise DriverError(f"{what} too fast: {'; '.join(bad)}")

    def min_duration(self, start: Sequence[float], end: Sequence[float]) -> float:
        """Shortest time in s to go from `start` to `end` (rad) with no joint over its limit."""
        return max(
            (abs(b - a) / v for a, b, v in zip(start, end, self.velocity, strict=True)),
            default=0.0,
        )


@dataclass(frozen=True)
class ArmState:
    """Latest arm state as received from the device.

    `positions` in rad and `velocities` in rad/s, one per joint in wire order (SDA: S, L, E, U,
    R, B, T). `stamp` is `time.monotonic()` in s when the joint feedback was received. Flags
    come from the controller status: `servo_on` (drives powered), `in_motion`, `alarm` (alarm
    or error active, `error_code` its code), `e_stopped`, `motion_possible` (ready to accept
    motion). A flag the device has not reported yet reads False.
    """

    positions: tuple[float, ...]
    velocities: tuple[float, ...]
    stamp: float
    servo_on: bool = False
    in_motion: bool = False
    alarm: bool = False
    error_code: int = 0
    e_stopped: bool = False
    motion_possible: bool = False


@dataclass(frozen=True)
class JointTarget:
    """A joint-space target: `positions` in rad, one per joint in wire order.

    `time_from_start` in s is the trajectory time of this point, counted from the start of the
    current trajectory (the driver's `trajectory_time` gives the time of the last point sent);
    it must be later than the previous point. None lets the driver pick the earliest time that
    keeps every joint within its velocity budget.

    `deadline` (time.monotonic() s, optional): the target must not reach the device after it.
    A driver checks it right before each transmission (BUSY retries included) and raises
    TargetExpiredError instead of sending a late target.
    """

    positions: tuple[float, ...]
    time_from_start: float | None = None
    deadline: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "positions", tuple(float(q) for q in self.positions))
        if self.time_from_start is not None:
            object.__setattr__(self, "time_from_start", float(self.time_from_start))
        if self.deadline is not None:
            object.__setattr__(self, "deadline", float(self.deadline))


class ArmDriver(MotionDevice):
    """One arm: connect, read its state, stream joint targets, stop, halt.

    `stop()` is a hold: motion stops and the next target starts a new trajectory. `halt()` (the
    e-stop, from MotionDevice) also stops motion but refuses every target until `resume()`.
    `disconnect()` leaves the arm safe: motion stopped and, where the device allows it, its
    motion mode ended and servos off. Use as a context manager to guarantee that.
    """

    @property
    @abc.abstractmethod
    def limits(self) -> JointLimits:
        """Joint limits the driver enforces on targets."""

    @abc.abstractmethod
    def read_state(self) -> ArmState:
        """Latest state received; raise DriverError if none has been received."""

    @abc.abstractmethod
    def send_joint_target(self, target: JointTarget) -> None:
        """Send one target; raise DriverError if it is refused (invalid, stale state, fault),
        MotionHaltedError while halted, TargetExpiredError once its deadline has passed."""

    @property
    @abc.abstractmethod
    def trajectory_time(self) -> float:
        """Trajectory time in s of the last point accepted (0 before the first, after stop())."""

    @abc.abstractmethod
    def stop(self) -> None:
        """Stop motion now; the next target starts a new trajectory."""
