"""What every device driver shares: the connection life cycle and the context manager."""

from __future__ import annotations

import abc
import logging
import math
import threading
import time
from types import TracebackType
from typing import Generic, Protocol, Self, TypeVar

from drivers.errors import DriverError, MotionHaltedError, TargetExpiredError

logger = logging.getLogger(__name__)


class Device(abc.ABC):
    """A device link. `disconnect()` leaves the device safe (what that means is each kind's:
    the arm stops, the hand holds) and is idempotent; `with driver:` connects and always
    disconnects."""

    @abc.abstractmethod
    def connect(self) -> None:
        """Open the link and make the device ready; DriverError if it does not answer."""

    @abc.abstractmethod
    def disconnect(self) -> None:
        """Leave the device safe and close the link. Safe to call twice."""

    @property
    @abc.abstractmethod
    def is_connected(self) -> bool:
        """True between a successful `connect()` and `disconnect()` (and no latched fault)."""

    def __enter__(self) -> Self:
        self.connect()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.disconnect()


class MotionDevice(Device):
    """A device that moves (arm, hand) and can be halted.

    `halt()` is the e-stop of the driver: motion stops now and every motion command raises
    MotionHaltedError until `resume()` is called explicitly (the console does so on re-arm). It
    is idempotent and thread-safe, may be called while another thread is inside a command, and
    returns once nothing more can reach the device. `stop()`-like holds of a device kind are
    separate and do not latch.
    """

    _halted: threading.Event  # set in __new__, so subclasses need not call super().__init__()

    def __new__(cls, *args: object, **kwargs: object) -> Self:
        device = super().__new__(cls)
        device._halted = threading.Event()
        return device

    @property
    def halted(self) -> bool:
        """True between `halt()` and `resume()`."""
        return self._halted.is_set()

    def halt(self) -> None:
        """Stop motion and refuse every motion command until `resume()`."""
        first = not self._halted.is_set()
        self._halted.set()
        self._halt_motion()
        if first:
            logger.warning("%s halted: motion refused until resume()", type(self).__name__)

    def resume(self) -> None:
        """Accept motion commands again after `halt()` (the device does not move by itself)."""
        if self._halted.is_set():
            self._halted.clear()
            self._resume_motion()
            logger.info("%s resumed", type(self).__name__)

    @abc.abstractmethod
    def _halt_motion(self) -> None:
        """Stop the device's motion and drop anything queued (the halted flag is already set)."""

    def _resume_motion(self) -> None:
        """Undo what `_halt_motion` latched in the driver (the flag is already cleared)."""

    def _refuse_if_halted(self, what: str = "command") -> None:
        if self._halted.is_set():
            raise MotionHaltedError(
                f"{type(self).__name__} is halted (e-stop): {what} refused until resume()"
            )


def check_deadline(deadline: float | None, what: str = "command") -> None:
    """Raise TargetExpiredError if `deadline` (time.monotonic() s) is set and has passed."""
    if deadline is not None and not time.monotonic() <= deadline:
        late = time.monotonic() - deadline if math.isfinite(deadline) else math.inf
        raise TargetExpiredError(f"{what} expired {late * 1e3:.1f} ms ago: dropped, not sent")


class _Indexed(Protocol):
    @property
    def frame_index(self) -> int: ...


FrameT = TypeVar("FrameT", bound=_Indexed)


class FrameSource(Device, Generic[FrameT]):
    """A device that keeps only its latest frame (glove, camera).

    Drivers that receive frames on their own thread call `_notify_frame()` after storing one
    and set `poll_interval = None`, so `wait_for_frame` sleeps until then; sources computed on
    demand are polled every `poll_interval` s.
    """

    kind = "device"  # used in messages
    poll_interval: float | None = 0.001
    _frame_ready: threading.Condition  # set in __new__, like MotionDevice._halted

    def __new__(cls, *args: object, **kwargs: object) -> Self:
        source = super().__new__(cls)
        source._frame_ready = threading.Condition()
        return source

    @abc.abstractmethod
    def latest_frame(self) -> FrameT | None:
        """The newest frame, or None if none arrived yet."""

    def _notify_frame(self) -> None:
        """Wake every `wait_for_frame` caller: a new frame is stored."""
        with self._frame_ready:
            self._frame_ready.notify_all()

    def wait_for_frame(self, timeout: float = 1.0, newer_than: int | None = None) -> FrameT:
        """Wait for a frame (with frame_index != `newer_than`); DriverError after `timeout` s."""
        deadline = time.monotonic() + timeout
        with self._frame_ready:
            while True:
                frame = self.latest_frame()
                if frame is not None and (newer_than is None or frame.frame_index != newer_than):
                    return frame
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise DriverError(f"no {self.kind} frame within {timeout:.3f} s")
                poll = self.poll_interval
                self._frame_ready.wait(remaining if poll is None else min(remaining, poll))
