"""The MotoROS1 state link: a thread keeping the latest joint feedback and robot status."""

from __future__ import annotations

import logging
import math
import socket
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

from drivers.arm.arm import ArmState
from drivers.arm.motoros_config import LinkCounters, MotorosConfig
from drivers.arm.motoros_link import open_socket
from drivers.arm.motoros_protocol import (
    FrameReader,
    JointFeedback,
    Message,
    RobotStatus,
    ValidFields,
)
from drivers.errors import DriverError
from drivers.worker_thread import WorkerThread

logger = logging.getLogger(__name__)

Feedback = tuple[tuple[float, ...], tuple[float, ...], float]  # positions, velocities, stamp


class StateReader:
    """Keeps the latest JOINT_FEEDBACK of the configured group and ROBOT_STATUS, with their
    monotonic reception stamps; reconnects with backoff if the link drops. Non-finite or
    position-less feedback is counted and ignored."""

    def __init__(self, config: MotorosConfig, counters: LinkCounters) -> None:
        self.config, self._counters = config, counters
        self._cond = threading.Condition()
        self._sock: socket.socket | None = None
        self._worker = WorkerThread("motoros-state")
        self._feedback: Feedback | None = None
        self._status: tuple[RobotStatus, float] | None = None

    @property
    def alive(self) -> bool:
        return self._worker.is_alive

    def start(self) -> None:
        self._sock = open_socket(self.config, self.config.state_port, "state")
        self._worker.start(self._loop)

    def stop(self) -> None:
        self._worker.stopping.set()  # before the socket closes under the reader
        sock = self._sock
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        self._worker.stop()
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    # -- reading ---------------------------------------------------------------------------

    def read(self) -> ArmState:
        """The latest state; DriverError if no feedback arrived yet."""
        with self._cond:
            feedback, status = self._feedback, self._status
        if feedback is None:
            raise DriverError("no joint feedback received from the controller yet")
        positions, velocities, stamp = feedback
        s = status[0] if status else RobotStatus()
        return ArmState(
            positions=positions,
            velocities=velocities,
            stamp=stamp,
            servo_on=s.drives_powered == 1,
            in_motion=s.in_motion == 1,
            alarm=s.in_error == 1,
            error_code=s.error_code,
            e_stopped=s.e_stopped == 1,
            motion_possible=s.motion_possible == 1,
        )

    def wait_until(self, ready: Callable[[Any, Any], bool], timeout: float, message: str) -> None:
        """Block until `ready(feedback, status)`; DriverError with `message` after `timeout` s."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while not ready(self._feedback, self._status):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    garbled = self._counters.get("garbled_bytes")
                    raise DriverError(f"{message} ({garbled} garbled bytes received)")
                self._cond.wait(remaining)

    def wait_for_feedback(self, after: float, timeout: float) -> ArmState:
        """State once joint feedback stamped after `after` (monotonic s) arrives."""
        self.wait_until(
            lambda fb, st: fb is not None and fb[2] > after,
            timeout,
            f"no joint feedback for group {self.config.group} within {timeout:.2f} s",
        )
        return self.read()

    def wait_settled(self, after: float) -> ArmState:
        """Latest state once feedback and status newer than `after` show the arm not moving."""

        def settled(fb: Any, st: Any) -> bool:
            return (
                fb is not None
                and fb[2] > after
                and st is not None
                and st[1] > after
                and st[0].in_motion != 1
            )

        self.wait_until(
            settled,
            self.config.settle_timeout,
            "arm still moving or silent: cannot start a trajectory",
        )
        return self.read()

    def check_fresh(self) -> ArmState:
        """The latest state; DriverError if it is too old or shows an alarm or an e-stop."""
        state = self.read()
        age = time.monotonic() - state.stamp
        if age > self.config.max_feedback_age:
            raise DriverError(
                f"joint feedback is {age * 1e3:.0f} ms old (max "
                f"{self.config.max_feedback_age * 1e3:.0f} ms): motion refused"
            )
        if state.alarm:
            raise DriverError(f"controller alarm {state.error_code} active: motion refused")
        if state.e_stopped:
            raise DriverError("controller emergency stop active: motion refused")
        return state

    # -- the thread ------------------------------------------------------------------------

    def _loop(self) -> None:
        cfg = self.config
        backoff = cfg.reconnect_backoff_min
        reader = FrameReader(cfg.byte_order)
        while not self._worker.stopping.is_set():
            sock = self._sock
            if sock is None:
                try:
                    sock = open_socket(cfg, cfg.state_port, "state")
                except DriverError as e:
                    logger.debug("state reconnect failed: %s", e)
                    self._worker.stopping.wait(backoff)
                    backoff = min(backoff * 2.0, cfg.reconnect_backoff_max)
                    continue
                self._sock = sock
                reader = FrameReader(cfg.byte_order)
                self._counters.add("state_reconnects")
                backoff = cfg.reconnect_backoff_min
                logger.info("state link to %s reconnected", cfg.host)
            sock.settimeout(0.5)
            try:
                data = sock.recv(65536)
            except TimeoutError:
                continue
            except OSError:
                data = b""
            if not data:
                if not self._worker.stopping.is_set():
                    logger.warning("state link to %s lost; reconnecting", cfg.host)
                self._sock = None
                sock.close()
                continue
            garbled, errors = reader.garbled_bytes, reader.errors
            messages = reader.feed(data)
            self._counters.add("garbled_bytes", reader.garbled_bytes - garbled)
            self._counters.add("protocol_errors", reader.errors - errors)
            for msg in messages:
                self._on_message(msg)

    def _on_message(self, msg: Message) -> None:
        now = time.monotonic()
        if isinstance(msg, JointFeedback) and msg.group_no == self.config.group:
            n = self.config.joint_count
            positions = msg.positions[:n]
            has_velocity = msg.valid_fields & ValidFields.VELOCITY
            velocities = msg.velocities[:n] if has_velocity else (0.0,) * n
            has_position = msg.valid_fields & ValidFields.POSITION
            if not has_position or not _finite(positions + velocities):
                self._counters.add("bad_feedback")
                return
            with self._cond:
                self._feedback = (positions, velocities, now)
                self._counters.add("feedback_frames")
                self._cond.notify_all()
        elif isinstance(msg, RobotStatus):
            with self._cond:
                self._status = (msg, now)
                self._counters.add("status_frames")


def _finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)
