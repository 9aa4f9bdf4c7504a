"""Arm driver for a Yaskawa controller running MotoROS1 (simple_message over TCP)."""

from __future__ import annotations

import dataclasses
import logging
import math
import socket
import struct
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from drivers.arm.arm import ArmDriver, ArmState, JointLimits, JointTarget
from drivers.arm.motoros_protocol import (
    BYTE_ORDERS,
    ByteOrder,
    Command,
    FrameReader,
    JointFeedback,
    JointTrajPtFull,
    Message,
    MotoMotionCtrl,
    MotoMotionReply,
    MsgType,
    ProtocolError,
    Result,
    RobotStatus,
    ValidFields,
    describe_result,
    encode,
)
from drivers.arm.sda5f_limits import SDA5F_JOINT_NAMES, SDA5F_LIMITS
from drivers.errors import DriverConfigError, DriverError
from drivers.registry import register, reject_unknown_keys

logger = logging.getLogger(__name__)

_POINT_FIELDS = ValidFields.TIME | ValidFields.POSITION | ValidFields.VELOCITY
_F32 = struct.Struct("<f")


def _f32(x: float) -> float:
    return _F32.unpack(_F32.pack(x))[0]


@dataclass(frozen=True)
class MotorosConfig:
    """Settings of one MotoROS1 arm. Times in s, `max_trajectory_time` in s of trajectory time.

    `velocity_scale` (0..1] is the share of each joint's velocity limit used to time a target
    given without `time_from_start`; `min_segment_time` is the shortest such segment.
    """

    host: str
    motion_port: int = 50240
    state_port: int = 50241
    byte_order: ByteOrder = "little"
    group: int = 0
    joint_count: int = 7
    connect_timeout: float = 2.0
    reply_timeout: float = 1.0
    max_feedback_age: float = 0.2
    settle_timeout: float = 1.0
    busy_retry_delay: float = 0.005
    busy_timeout: float = 2.0
    min_segment_time: float = 0.02
    velocity_scale: float = 0.5
    max_trajectory_time: float = 14_000.0
    reconnect_backoff_min: float = 0.05
    reconnect_backoff_max: float = 1.0
    auto_enable: bool = True
    servo_off_on_disconnect: bool = True
    limits: JointLimits = SDA5F_LIMITS

    def __post_init__(self) -> None:
        if not isinstance(self.host, str) or not self.host:
            raise DriverConfigError(f"host {self.host!r} invalid (accepted: a host name or IP)")
        if self.byte_order not in BYTE_ORDERS:
            raise DriverConfigError(
                f"byte_order {self.byte_order!r} invalid (accepted: {BYTE_ORDERS})"
            )
        for name in ("motion_port", "state_port"):
            port = getattr(self, name)
            if not isinstance(port, int) or not 0 < port < 65536:
                raise DriverConfigError(f"{name} {port!r} invalid (accepted: 1..65535)")
        if not isinstance(self.group, int) or not 0 <= self.group <= 3:
            raise DriverConfigError(f"group {self.group!r} invalid (accepted: 0..3)")
        if self.joint_count != self.limits.joint_count or not 1 <= self.joint_count <= 10:
            raise DriverConfigError(
                f"joint_count {self.joint_count} must match the limits "
                f"({self.limits.joint_count} joints) and be 1..10"
            )
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and not (isinstance(value, int | float) and value > 0):
                raise DriverConfigError(f"{f.name} {value!r} invalid (accepted: a number > 0)")
        if self.velocity_scale > 1.0:
            raise DriverConfigError(
                f"velocity_scale {self.velocity_scale} invalid (accepted: 0..1]"
            )

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> MotorosConfig:
        """Build from a config mapping; `limits` may be a mapping of lower/upper/velocity lists."""
        reject_unknown_keys(cls, config, "motoros arm config")
        if "host" not in config:
            raise DriverConfigError("motoros arm config needs 'host' (controller address)")
        params = dict(config)
        limits = params.get("limits")
        if isinstance(limits, Mapping):
            try:
                params["limits"] = JointLimits(
                    names=tuple(limits.get("names", SDA5F_JOINT_NAMES)),
                    lower=tuple(limits["lower"]),
                    upper=tuple(limits["upper"]),
                    velocity=tuple(limits["velocity"]),
                )
            except (KeyError, TypeError, ValueError) as e:
                raise DriverConfigError(
                    f"motoros arm limits invalid ({e}); give lower/upper (rad) and velocity "
                    f"(rad/s) lists"
                ) from e
        return cls(**params)


@dataclass(frozen=True)
class MotorosLinkStats:
    """Counters of the two links since the driver was built."""

    feedback_frames: int
    status_frames: int
    garbled_bytes: int
    protocol_errors: int
    bad_feedback: int
    state_reconnects: int
    busy_retries: int
    points_sent: int


@register("arm", "motoros")
def build_motoros_arm(config: Mapping[str, Any]) -> MotorosArm:
    """Registry factory: `{"type": "motoros", "host": ..., ...}` (see MotorosConfig)."""
    return MotorosArm(MotorosConfig.from_mapping(config))


class MotorosArm(ArmDriver):
    """One control group of a MotoROS1 controller, streamed point by point.

    State port: a thread keeps the latest JOINT_FEEDBACK of `group` and ROBOT_STATUS with
    their monotonic reception stamps, and reconnects with backoff if the link drops. Motion
    port: synchronous requests; a lost link, a missing or garbled reply latches a fault (the
    socket is closed, which makes MotoROS stop motion) until `reconnect()`. The first target
    of a trajectory enables motion (CHECK_MOTION_READY / START_TRAJ_MODE, if `auto_enable`)
    and sends sequence 0 at the current position; BUSY replies are retried until
    `busy_timeout`, so `send_joint_target` blocks while the controller is busy (backpressure).
    Targets with NaN/inf, outside the limits, too fast, or sent while the feedback is older
    than `max_feedback_age` or an alarm is active raise DriverError and send nothing.

    Velocities are backward finite differences, so the arm reaches each point still moving;
    for smooth streaming give `time_from_start = trajectory_time + stream period` so segments
    abut (automatic timing picks the shortest segment, and the arm waits between sparse
    targets).
    """

    def __init__(self, config: MotorosConfig) -> None:
        self.config = config
        self._motion_lock = threading.RLock()
        self._abort = threading.Event()
        self._closing = threading.Event()
        self._state_cond = threading.Condition()
        self._motion_sock: socket.socket | None = None
        self._motion_reader = FrameReader(config.byte_order, strict=True)
        self._state_sock: socket.socket | None = None
        self._state_thread: threading.Thread | None = None
        self._fault: str | None = None
        self._feedback: tuple[tuple[float, ...], tuple[float, ...], float] | None = None
        self._status: tuple[RobotStatus, float] | None = None
        self._ctrl_seq = 0
        self._traj_active = False
        self._seq = 0
        self._last_time = 0.0
        self._last_positions: tuple[float, ...] = ()
        self._count_lock = threading.Lock()
        self._counts = dict.fromkeys((f.name for f in dataclasses.fields(MotorosLinkStats)), 0)

    # -- ArmDriver -------------------------------------------------------------------------

    @property
    def limits(self) -> JointLimits:
        return self.config.limits

    @property
    def is_connected(self) -> bool:
        return self._motion_sock is not None and self._fault is None and self._state_alive()

    @property
    def trajectory_time(self) -> float:
        """Trajectory time in s of the last point accepted (0 before the first)."""
        return self._last_time if self._traj_active else 0.0

    @property
    def fault(self) -> str | None:
        """Why the motion link is faulted, or None."""
        return self._fault

    @property
    def stats(self) -> MotorosLinkStats:
        """Link counters (garbled bytes, BUSY retries, reconnects, ...)."""
        with self._count_lock:
            return MotorosLinkStats(**self._counts)

    def _count(self, name: str, n: int = 1) -> None:
        with self._count_lock:
            self._counts[name] += n

    def connect(self) -> None:
        if self.is_connected:
            return
        self._shutdown()
        cfg = self.config
        self._closing.clear()
        try:
            self._state_sock = self._open(cfg.state_port, "state")
            self._state_thread = threading.Thread(
                target=self._state_loop, daemon=True, name="motoros-state"
            )
            self._state_thread.start()
            self._motion_sock = self._open(cfg.motion_port, "motion")
            self._fault = None
            self._command(Command.CHECK_MOTION_READY)
            self.wait_for_state(after=0.0, timeout=cfg.connect_timeout)
        except DriverError as e:
            self._shutdown()
            raise DriverError(
                f"cannot connect to MotoROS at {cfg.host} ({e}); check host, ports and "
                f"byte_order={cfg.byte_order!r}"
            ) from e
        logger.info("connected to MotoROS at %s (group %d)", cfg.host, cfg.group)

    def disconnect(self) -> None:
        with self._motion_lock:
            if self._motion_sock is not None and self._fault is None:
                commands = [Command.STOP_MOTION, Command.STOP_TRAJ_MODE]
                if self.config.servo_off_on_disconnect:
                    commands.append(Command.STOP_SERVOS)
                for command in commands:
                    try:
                        reply = self._command(command)
                    except DriverError as e:
                        logger.warning("disconnect: %s failed: %s", command.name, e)
                        break
                    if reply.result != Result.SUCCESS:
                        logger.warning(
                            "disconnect: %s answered %s",
                            command.name,
                            describe_result(reply.result, reply.subcode),
                        )
            self._shutdown()
        logger.info("disconnected from MotoROS at %s", self.config.host)

    def read_state(self) -> ArmState:
        with self._state_cond:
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

    def send_joint_target(self, target: JointTarget) -> None:
        cfg, limits = self.config, self.config.limits
        limits.check_positions(target.positions)
        tfs = target.time_from_start
        if tfs is not None and not math.isfinite(tfs):
            raise DriverError(f"time_from_start {tfs} is not finite")
        q = target.positions
        with self._motion_lock:
            self._check_link()
            state = self._check_state_fresh()
            if not self._traj_active:
                self._start_trajectory()
            last_t, last_q = self._last_time, self._last_positions
            if tfs is None:
                tfs = last_t + max(
                    cfg.min_segment_time, limits.min_duration(last_q, q) / cfg.velocity_scale
                )
            if not _f32(tfs) > _f32(last_t):
                raise DriverError(
                    f"time_from_start {tfs} s must be after the previous point's {last_t} s"
                )
            if tfs > cfg.max_trajectory_time:
                raise DriverError(
                    f"trajectory time {tfs:.0f} s exceeds {cfg.max_trajectory_time:.0f} s: "
                    f"call stop() to start a new trajectory"
                )
            dt = _f32(tfs) - _f32(last_t)
            velocities = tuple((b - a) / dt for a, b in zip(last_q, q, strict=True))
            limits.check_velocities(velocities, what=f"target reached in {dt:.3f} s")
            point = JointTrajPtFull(
                group_no=cfg.group,
                sequence=self._seq + 1,
                valid_fields=_POINT_FIELDS,
                time=tfs,
                positions=q,
                velocities=velocities,
            )
            self._send_point(point)
            self._seq, self._last_time, self._last_positions = point.sequence, tfs, q
            logger.debug(
                "point %d at %.3f s sent (feedback age %.1f ms)",
                point.sequence,
                tfs,
                (time.monotonic() - state.stamp) * 1e3,
            )

    def stop(self) -> None:
        self._abort.set()
        try:
            with self._motion_lock:
                self._traj_active = False
                if self._fault is not None:
                    logger.warning(
                        "stop: motion link faulted (%s); its closed socket stops MotoROS motion",
                        self._fault,
                    )
                    return
                if self._motion_sock is None:
                    return
                reply = self._command(Command.STOP_MOTION)
                if reply.result != Result.SUCCESS:
                    raise DriverError(
                        f"STOP_MOTION refused: {describe_result(reply.result, reply.subcode)}"
                    )
        finally:
            self._abort.clear()

    # -- MotoROS extras --------------------------------------------------------------------

    def enable(self) -> None:
        """Make the controller ready for motion (START_TRAJ_MODE also switches servos on)."""
        with self._motion_lock:
            if self._command(Command.CHECK_MOTION_READY).result == Result.SUCCESS:
                return
            reply = self._command(Command.START_TRAJ_MODE)
            if reply.result != Result.SUCCESS:
                raise DriverError(
                    f"START_TRAJ_MODE refused: {describe_result(reply.result, reply.subcode)}"
                )
            logger.info("MotoROS trajectory mode started")

    def reset_alarm(self) -> None:
        """Ask the controller to reset its alarm (RESET_ALARM); raise DriverError if refused."""
        with self._motion_lock:
            reply = self._command(Command.RESET_ALARM)
            if reply.result != Result.SUCCESS:
                raise DriverError(
                    f"RESET_ALARM refused: {describe_result(reply.result, reply.subcode)}"
                )

    def reconnect(self) -> None:
        """Reopen the motion link and clear a latched fault."""
        with self._motion_lock:
            self._close_motion()
            self._motion_sock = self._open(self.config.motion_port, "motion")
            self._fault = None
            self._command(Command.CHECK_MOTION_READY)
        logger.info("motion link to %s reopened", self.config.host)

    def wait_for_state(self, after: float, timeout: float) -> ArmState:
        """State once joint feedback stamped after `after` (monotonic s) arrives.

        Raise DriverError if none arrives within `timeout` s.
        """
        self._wait_until(
            lambda fb, st: fb is not None and fb[2] > after,
            timeout,
            f"no joint feedback for group {self.config.group} within {timeout:.2f} s",
        )
        return self.read_state()

    def _wait_until(self, ready: Callable[[Any, Any], bool], timeout: float, message: str) -> None:
        deadline = time.monotonic() + timeout
        with self._state_cond:
            while not ready(self._feedback, self._status):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise DriverError(
                        f"{message} ({self._counts['garbled_bytes']} garbled bytes received)"
                    )
                self._state_cond.wait(remaining)

    # -- motion link -----------------------------------------------------------------------

    def _open(self, port: int, kind: str) -> socket.socket:
        try:
            sock = socket.create_connection((self.config.host, port), self.config.connect_timeout)
        except OSError as e:
            raise DriverError(f"{kind} port {self.config.host}:{port} unreachable: {e}") from e
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        return sock

    def _check_link(self) -> None:
        if self._fault is not None:
            raise DriverError(f"motion link faulted ({self._fault}); call reconnect()")
        if self._motion_sock is None:
            raise DriverError("arm not connected: call connect()")

    def _latch(self, reason: str) -> DriverError:
        self._fault = reason
        self._traj_active = False
        self._close_motion()
        logger.error("motion link fault: %s", reason)
        return DriverError(f"motion link fault: {reason}; call reconnect()")

    def _request(self, msg: MotoMotionCtrl | JointTrajPtFull) -> MotoMotionReply:
        self._check_link()
        sock = self._motion_sock
        assert sock is not None
        name = Command(msg.command).name if isinstance(msg, MotoMotionCtrl) else "point"
        expected = msg.command if isinstance(msg, MotoMotionCtrl) else MsgType.JOINT_TRAJ_PT_FULL
        deadline = time.monotonic() + self.config.reply_timeout
        try:
            sock.sendall(encode(msg, self.config.byte_order))
            while True:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise TimeoutError
                sock.settimeout(remaining)
                data = sock.recv(4096)
                if not data:
                    raise ConnectionError("peer closed the connection")
                for reply in self._motion_reader.feed(data):
                    if not isinstance(reply, MotoMotionReply):
                        logger.debug("ignoring %s on the motion port", type(reply).__name__)
                        continue
                    if reply.sequence != msg.sequence or reply.command != expected:
                        raise ProtocolError(
                            f"reply to {reply.command}/{reply.sequence} while waiting for "
                            f"{int(expected)}/{msg.sequence}"
                        )
                    return reply
        except TimeoutError as e:
            raise self._latch(f"no reply to {name} within {self.config.reply_timeout} s") from e
        except ProtocolError as e:
            self._count("protocol_errors")
            raise self._latch(f"garbled reply to {name}: {e}") from e
        except OSError as e:
            raise self._latch(f"link lost during {name}: {e}") from e

    def _command(self, command: Command) -> MotoMotionReply:
        self._ctrl_seq += 1
        return self._request(MotoMotionCtrl(self.config.group, self._ctrl_seq, command))

    def _send_point(self, point: JointTrajPtFull) -> None:
        deadline = time.monotonic() + self.config.busy_timeout
        while True:
            reply = self._request(point)
            if reply.result == Result.SUCCESS:
                self._count("points_sent")
                return
            if reply.result != Result.BUSY:
                self._traj_active = False
                why = describe_result(reply.result, reply.subcode)
                raise DriverError(f"point {point.sequence} refused: {why}")
            self._count("busy_retries")
            if time.monotonic() > deadline:
                raise DriverError(
                    f"point {point.sequence} still BUSY after {self.config.busy_timeout} s"
                )
            if self._abort.wait(self.config.busy_retry_delay):
                raise DriverError(f"point {point.sequence} abandoned: stop() requested")
            self._check_state_fresh()

    def _start_trajectory(self) -> None:
        if self.config.auto_enable:
            self.enable()
        elif self._command(Command.CHECK_MOTION_READY).result != Result.SUCCESS:
            raise DriverError("controller not ready for motion: call enable()")
        t0 = time.monotonic()
        state = self._wait_settled(t0)
        n = self.config.joint_count
        start = JointTrajPtFull(
            group_no=self.config.group,
            sequence=0,
            valid_fields=_POINT_FIELDS,
            time=0.0,
            positions=state.positions,
            velocities=(0.0,) * n,
        )
        self._send_point(start)
        self._traj_active = True
        self._seq, self._last_time, self._last_positions = 0, 0.0, state.positions
        logger.info("trajectory started at the current position")

    def _wait_settled(self, after: float) -> ArmState:
        """Latest state once feedback and status newer than `after` show the arm not moving."""

        def settled(fb: Any, st: Any) -> bool:
            return (
                fb is not None
                and fb[2] > after
                and st is not None
                and st[1] > after
                and st[0].in_motion != 1
            )

        self._wait_until(
            settled,
            self.config.settle_timeout,
            "arm still moving or silent: cannot start a trajectory",
        )
        return self.read_state()

    def _check_state_fresh(self) -> ArmState:
        state = self.read_state()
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

    def _close_motion(self) -> None:
        sock, self._motion_sock = self._motion_sock, None
        self._motion_reader = FrameReader(self.config.byte_order, strict=True)
        if sock is not None:
            sock.close()

    def _shutdown(self) -> None:
        self._traj_active = False
        self._close_motion()
        self._closing.set()
        sock = self._state_sock
        if sock is not None:
            try:
                sock.shutdown(socket.SHUT_RDWR)
            except OSError:
                pass
        if self._state_thread is not None and self._state_thread is not threading.current_thread():
            self._state_thread.join(timeout=2.0)
        self._state_thread = None
        if self._state_sock is not None:
            self._state_sock.close()
            self._state_sock = None

    # -- state link ------------------------------------------------------------------------

    def _state_alive(self) -> bool:
        return self._state_thread is not None and self._state_thread.is_alive()

    def _state_loop(self) -> None:
        cfg = self.config
        backoff = cfg.reconnect_backoff_min
        reader = FrameReader(cfg.byte_order)
        while not self._closing.is_set():
            sock = self._state_sock
            if sock is None:
                try:
                    sock = self._open(cfg.state_port, "state")
                except DriverError as e:
                    logger.debug("state reconnect failed: %s", e)
                    self._closing.wait(backoff)
                    backoff = min(backoff * 2.0, cfg.reconnect_backoff_max)
                    continue
                self._state_sock = sock
                reader = FrameReader(cfg.byte_order)
                self._count("state_reconnects")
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
                if not self._closing.is_set():
                    logger.warning("state link to %s lost; reconnecting", cfg.host)
                self._state_sock = None
                sock.close()
                continue
            garbled, errors = reader.garbled_bytes, reader.errors
            messages = reader.feed(data)
            self._count("garbled_bytes", reader.garbled_bytes - garbled)
            self._count("protocol_errors", reader.errors - errors)
            for msg in messages:
                self._on_state_message(msg)

    def _on_state_message(self, msg: Message) -> None:
        now = time.monotonic()
        if isinstance(msg, JointFeedback) and msg.group_no == self.config.group:
            n = self.config.joint_count
            positions = msg.positions[:n]
            has_velocity = msg.valid_fields & ValidFields.VELOCITY
            velocities = msg.velocities[:n] if has_velocity else (0.0,) * n
            has_position = msg.valid_fields & ValidFields.POSITION
            if not has_position or not _finite(positions + velocities):
                self._count("bad_feedback")
                return
            with self._state_cond:
                self._feedback = (positions, velocities, now)
                self._count("feedback_frames")
                self._state_cond.notify_all()
        elif isinstance(msg, RobotStatus):
            with self._state_cond:
                self._status = (msg, now)
                self._count("status_frames")


def _finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)
