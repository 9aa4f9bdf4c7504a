"""Abstract arm driver and its state and target types (the joint limits: sim/arm_limits.py)."""

from __future__ import annotations

import abc
from dataclasses import dataclass

from drivers.device import MotionDevice
from sim.arm_limits import JointLimits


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
