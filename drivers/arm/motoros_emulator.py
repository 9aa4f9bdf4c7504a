"""MotoROS1 controller emulator: motion and state servers speaking simple_message over TCP."""

from __future__ import annotations

import argparse
import collections
import logging
import math
import socket
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from drivers.arm.motoros_group import INTERPOLATION_PERIOD_S, QUEUE_SIZE, GroupMotion
from drivers.arm.motoros_protocol import (
    BYTE_ORDERS,
    ByteOrder,
    Command,
    CommType,
    FrameReader,
    InvalidSubcode,
    JointFeedback,
    JointFeedbackEx,
    JointTrajPtFull,
    Message,
    MotoMotionCtrl,
    MotoMotionReply,
    MsgType,
    NotReadySubcode,
    Result,
    RobotStatus,
    ValidFields,
    encode,
)
from drivers.arm.trajectory_player import JointSegment
from sim.arm_limits import SDA5F_LIMITS, JointLimits

logger = logging.getLogger(__name__)

_POLL_S = 0.1
_REQUIRED_FIELDS = ValidFields.TIME | ValidFields.POSITION | ValidFields.VELOCITY


@dataclass(frozen=True)
class EmulatorStatus:
    """Snapshot of the emulated controller: `positions` rad of each group, flags, client counts."""

    positions: tuple[tuple[float, ...], ...]
    servo_on: bool
    traj_mode: bool
    alarm_code: int
    in_motion: bool
    motion_clients: int
    state_clients: int
    points_accepted: int
    busy_replies_sent: int
    garbled_bytes: int
    points_received: int  # JOINT_TRAJ_PT_FULL requests, accepted or not


@dataclass
class _Client:
    sock: socket.socket
    kind: str
    reader: FrameReader | None = None
    send_lock: threading.Lock = field(default_factory=threading.Lock)


class MotorosEmulator:
    """A MotoROS1 controller on `host`: motion server (requests/replies) and state server.

    Behaviour modelled on MotoROS1: JOINT_FEEDBACK (per group, plus JOINT_FEEDBACK_EX with two
    or more groups) and ROBOT_STATUS pushed every `state_period` s; trajectory points need
    START_TRAJ_MODE (which switches servos on, as the controller does), sequence 0 must match
    the current position within `start_tolerance` rad, times must increase; a point is taken
    from its one-point slot into the group's increment queue within an interpolation period,
    and another one meanwhile, or while the queue is full, gets BUSY
    (drivers/arm/motoros_group.py). Queued points are interpolated linearly, never faster than
    the joint velocity limits. An injected alarm stops motion and servos and
    refuses motion with ALARM until RESET_ALARM (or `clear_alarm()`). Garbage bytes are counted
    and skipped; a dropped motion client stops motion. Port 0 picks a free port
    (see `motion_port`/`state_port` after `start()`).
    """

    def __init__(
        self,
        host: str = "127.0.0.1",
        motion_port: int = 50240,
        state_port: int = 50241,
        byte_order: ByteOrder = "little",
        joint_count: int = 7,
        group_count: int = 1,
        limits: JointLimits = SDA5F_LIMITS,
        initial_positions: Sequence[float] | None = None,
        state_period: float = 0.025,
        start_tolerance: float = 1e-3,
        servo_on: bool = False,
        interpolation_period: float = INTERPOLATION_PERIOD_S,
        queue_size: int = QUEUE_SIZE,
    ) -> None:
        """`interpolation_period` (s), `queue_size` (periods): the controller's increment queue
        (drivers/arm/motoros_group.py)."""
        if byte_order not in BYTE_ORDERS:
            raise ValueError(f"byte order {byte_order!r} unknown (accepted: {BYTE_ORDERS})")
        if limits.joint_count != joint_count:
            raise ValueError(f"limits cover {limits.joint_count} joints, expected {joint_count}")
        if not 1 <= group_count <= 4:
            raise ValueError(f"group_count {group_count} out of range (accepted: 1..4)")
        self.host = host
        self.motion_port = motion_port
        self.state_port = state_port
        self.byte_order: ByteOrder = byte_order
        self.joint_count = joint_count
        self.limits = limits
        self.state_period = state_period
        self.start_tolerance = start_tolerance
        self.busy_replies = 0
        """Answer this many next trajectory points (sequence > 0) with BUSY, then resume."""
        q0 = list(initial_positions) if initial_positions is not None else [0.0] * joint_count
        if len(q0) != joint_count:
            raise ValueError(f"initial_positions has {len(q0)} values, expected {joint_count}")
        self._groups = [
            GroupMotion(list(q0), limits, interpolation_period, queue_size)
            for _ in range(group_count)
        ]
        self._servo_on = servo_on
        self._traj_mode = False
        self._alarm_code = 0
        self._points_accepted = 0
        self._points_received = 0
        self._busy_sent = 0
        self._garbled = 0
        self._garble_next_reply = False
        self._state_paused = False
        self.requests: collections.deque[Message] = collections.deque(maxlen=10_000)
        """Requests received on the motion port, oldest first."""
        self._lock = threading.RLock()
        self._clients: list[_Client] = []
        self._listeners: list[socket.socket] = []
        self._threads: list[threading.Thread] = []
        self._stop = threading.Event()

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> MotorosEmulator:
        """Bind both ports and start serving; returns self."""
        self._stop.clear()
        motion = socket.create_server((self.host, self.motion_port))
        state = socket.create_server((self.host, self.state_port))
        for s in (motion, state):
            s.settimeout(_POLL_S)
        self._listeners = [motion, state]
        self.motion_port = motion.getsockname()[1]
        self.state_port = state.getsockname()[1]
        self._spawn(self._accept_loop, motion, "motion")
        self._spawn(self._accept_loop, state, "state")
        self._spawn(self._state_loop)
        logger.info(
            "MotoROS emulator on %s: motion port %d, state port %d, %s-endian",
            self.host,
            self.motion_port,
            self.state_port,
            self.byte_order,
        )
        return self

    def stop(self) -> None:
        """Close every socket and join the threads."""
        self._stop.set()
        self.drop_clients()
        for s in self._listeners:
            s.close()
        for t in self._threads:
            if t is not threading.current_thread():
                t.join(timeout=2.0)
        self._threads = []
        self._listeners = []

    def __enter__(self) -> MotorosEmulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    # -- test controls ---------------------------------------------------------------------

    def status(self) -> EmulatorStatus:
        """Current controller state (motion advanced to now)."""
        with self._lock:
            self._advance_all(time.monotonic())
            return EmulatorStatus(
                positions=tuple(tuple(g.positions) for g in self._groups),
                servo_on=self._servo_on,
                traj_mode=self._traj_mode,
                alarm_code=self._alarm_code,
                in_motion=any(g.moving for g in self._groups),
                motion_clients=sum(c.kind == "motion" for c in self._clients),
                state_clients=sum(c.kind == "state" for c in self._clients),
                points_accepted=self._points_accepted,
                busy_replies_sent=self._busy_sent,
                garbled_bytes=self._garbled,
                points_received=self._points_received,
            )

    def executed_segments(self, group: int = 0) -> list[JointSegment]:
        """Segments of `group` the emulated arm started, oldest first (the last 20,000)."""
        with self._lock:
            self._advance_all(time.monotonic())
            return list(self._groups[group].executed)

    def inject_alarm(self, code: int = 4100) -> None:
        """Raise a controller alarm: motion stops, servos and trajectory mode go off."""
        with self._lock:
            self._halt()
            self._alarm_code = code
            self._servo_on = False
            self._traj_mode = False
        logger.info("emulator alarm %d injected", code)

    def clear_alarm(self) -> None:
        """Clear the alarm as RESET_ALARM does."""
        with self._lock:
            self._alarm_code = 0

    def set_servo(self, on: bool) -> None:
        """Switch servo power; off also stops motion and ends trajectory mode."""
        with self._lock:
            if not on:
                self._halt()
                self._traj_mode = False
            self._servo_on = on

    def pause_state_push(self, paused: bool) -> None:
        """Stop (True) or resume (False) the periodic state push, keeping clients connected."""
        with self._lock:
            self._state_paused = paused

    def inject_state_garbage(self, data: bytes) -> None:
        """Send raw bytes to every state client, between two whole frames."""
        for c in self._client_list("state"):
            self._send(c, data)

    def garble_next_reply(self) -> None:
        """Replace the next motion reply with bytes that are not a frame."""
        with self._lock:
            self._garble_next_reply = True

    def drop_clients(self, kind: str | None = None) -> None:
        """Abruptly close client connections ("motion", "state" or both)."""
        for c in self._client_list(kind):
            self._close(c)

    # -- sockets ---------------------------------------------------------------------------

    def _spawn(self, target: Callable[..., None], *args: object) -> None:
        name = f"motoros-emu-{target.__name__}"
        t = threading.Thread(target=target, args=args, daemon=True, name=name)
        t.start()
        self._threads.append(t)

    def _client_list(self, kind: str | None) -> list[_Client]:
        with self._lock:
            return [c for c in self._clients if kind is None or c.kind == kind]

    def _accept_loop(self, listener: socket.socket, kind: str) -> None:
        while not self._stop.is_set():
            try:
                sock, peer = listener.accept()
            except TimeoutError:
                continue
            except OSError:
                return
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            sock.settimeout(_POLL_S if kind == "motion" else 1.0)
            client = _Client(sock, kind, FrameReader(self.byte_order) if kind == "motion" else None)
            logger.info("emulator %s client connected from %s", kind, peer)
            if kind == "motion":
                for old in self._client_list("motion"):
                    logger.info("emulator: new motion client replaces the previous one")
                    self._close(old)
            with self._lock:
                self._clients.append(client)
            if kind == "motion":
                self._spawn(self._motion_loop, client)

    def _close(self, c: _Client) -> None:
        with self._lock:
            if c not in self._clients:
                return
            self._clients.remove(c)
            if c.kind == "motion":
                self._halt()
        try:
            c.sock.shutdown(socket.SHUT_RDWR)
        except OSError:
            pass
        c.sock.close()

    def _send(self, c: _Client, data: bytes) -> bool:
        try:
            with c.send_lock:
                c.sock.sendall(data)
            return True
        except OSError:
            self._close(c)
            return False

    def _motion_loop(self, c: _Client) -> None:
        assert c.reader is not None
        while not self._stop.is_set():
            try:
                data = c.sock.recv(4096)
            except TimeoutError:
                continue
            except OSError:
                break
            if not data:
                break
            before = c.reader.garbled_bytes
            messages = c.reader.feed(data)
            with self._lock:
                self._garbled += c.reader.garbled_bytes - before
            for msg in messages:
                reply = self._handle(msg)
                if reply is None:
                    continue
                with self._lock:
                    garble, self._garble_next_reply = self._garble_next_reply, False
                out = b"\xa5" * 20 if garble else encode(reply, self.byte_order)
                if not self._send(c, out):
                    return
        logger.info("emulator motion client disconnected")
        self._close(c)

    def _state_loop(self) -> None:
        next_t = time.monotonic()
        while not self._stop.wait(max(0.0, next_t - time.monotonic())):
            next_t = max(next_t + self.state_period, time.monotonic() - self.state_period)
            with self._lock:
                if self._state_paused:
                    continue
            frames = self._state_frames()
            for c in self._client_list("state"):
                self._send(c, frames)

    def _state_frames(self) -> bytes:
        with self._lock:
            self._advance_all(time.monotonic())
            feedback = [
                JointFeedback(
                    group_no=i,
                    valid_fields=ValidFields.POSITION | ValidFields.VELOCITY,
                    positions=tuple(g.positions),
                    velocities=tuple(g.velocities),
                )
                for i, g in enumerate(self._groups)
            ]
            status = RobotStatus(
                drives_powered=int(self._servo_on),
                e_stopped=0,
                error_code=self._alarm_code,
                in_error=int(self._alarm_code != 0),
                in_motion=int(any(g.moving for g in self._groups)),
                mode=2,
                motion_possible=int(self._ready()),
            )
        frames = [encode(f, self.byte_order) for f in feedback]
        if len(feedback) >= 2:
            frames.append(encode(JointFeedbackEx(tuple(feedback)), self.byte_order))
        frames.append(encode(status, self.byte_order))
        return b"".join(frames)

    # -- controller logic (called with the lock held) --------------------------------------

    def _ready(self) -> bool:
        return self._servo_on and self._traj_mode and self._alarm_code == 0

    def _not_ready_subcode(self) -> int:
        if self._alarm_code:
            return NotReadySubcode.ALARM
        if not self._servo_on:
            return NotReadySubcode.SERVO_OFF
        return NotReadySubcode.NOT_STARTED

    def _halt(self) -> None:
        now = time.monotonic()
        for g in self._groups:
            g.halt(now)

    def _advance_all(self, now: float) -> None:
        for g in self._groups:
            g.advance(now)

    def _handle(self, msg: Message) -> MotoMotionReply | None:
        if msg.comm_type != CommType.SERVICE_REQUEST:
            return None
        with self._lock:
            self.requests.append(msg)
            if isinstance(msg, MotoMotionCtrl):
                result, subcode = self._control(msg.command)
                return MotoMotionReply(msg.group_no, msg.sequence, msg.command, result, subcode)
            if isinstance(msg, JointTrajPtFull):
                self._points_received += 1
                result, subcode = self._point(msg)
                return MotoMotionReply(
                    msg.group_no, msg.sequence, MsgType.JOINT_TRAJ_PT_FULL, result, subcode
                )
            return MotoMotionReply(-1, -1, msg.MSG_TYPE, Result.INVALID, InvalidSubcode.MSGTYPE)

    def _control(self, command: int) -> tuple[int, int]:
        if command == Command.CHECK_MOTION_READY:
            if self._ready():
                return Result.SUCCESS, 0
            return Result.FAILURE, self._not_ready_subcode()
        if command == Command.CHECK_QUEUE_CNT:
            self._advance_all(time.monotonic())
            count = sum(g.points_in_queue for g in self._groups)
            return Result.SUCCESS, count
        if command == Command.STOP_MOTION:
            self._halt()
            return Result.SUCCESS, 0
        if command == Command.START_SERVOS:
            if self._alarm_code:
                return Result.FAILURE, 0
            self._servo_on = True
            return Result.SUCCESS, 0
        if command == Command.STOP_SERVOS:
            self.set_servo(False)
            return Result.SUCCESS, 0
        if command == Command.RESET_ALARM:
            self._alarm_code = 0
            return Result.SUCCESS, 0
        if command == Command.START_TRAJ_MODE:
            if self._alarm_code:
                return Result.ALARM, self._alarm_code
            self._servo_on = True
            self._traj_mode = True
            return Result.SUCCESS, 0
        if command in (Command.STOP_TRAJ_MODE, Command.DISCONNECT):
            self._advance_all(time.monotonic())
            if any(g.moving for g in self._groups):
                return Result.FAILURE, 0
            self._halt()
            self._traj_mode = False
            return Result.SUCCESS, 0
        return Result.INVALID, InvalidSubcode.COMMAND

    def _point(self, p: JointTrajPtFull) -> tuple[int, int]:
        if self._alarm_code:
            return Result.ALARM, self._alarm_code
        if not self._ready():
            return Result.NOT_READY, self._not_ready_subcode()
        if not 0 <= p.group_no < len(self._groups):
            return Result.INVALID, InvalidSubcode.GROUPNO
        if (p.valid_fields & _REQUIRED_FIELDS) != _REQUIRED_FIELDS:
            return Result.INVALID, InvalidSubcode.DATA_INSUFFICIENT
        n = self.joint_count
        q, v = p.positions[:n], p.velocities[:n]
        if not all(math.isfinite(x) for x in (*q, *v, p.time)):
            return Result.INVALID, InvalidSubcode.DATA
        if any(abs(x) > vmax * (1 + 1e-4) for x, vmax in zip(v, self.limits.velocity, strict=True)):
            return Result.INVALID, InvalidSubcode.DATA_SPEED
        now = time.monotonic()
        g = self._groups[p.group_no]
        g.advance(now)
        if p.sequence == 0:
            if g.moving or any(
                abs(a - b) > self.start_tolerance for a, b in zip(q, g.positions, strict=True)
            ):
                return Result.INVALID, InvalidSubcode.DATA_START_POS
            g.started, g.last_time = True, p.time
            return Result.SUCCESS, 0
        if p.sequence < 0 or not g.started:
            return Result.INVALID, InvalidSubcode.SEQUENCE
        bounds = zip(q, self.limits.lower, self.limits.upper, strict=True)
        if any(not lo <= x <= hi for x, lo, hi in bounds):
            return Result.INVALID, InvalidSubcode.DATA_POSITION
        if p.time <= g.last_time:
            return Result.INVALID, InvalidSubcode.DATA_TIME
        if self.busy_replies > 0 or g.busy(now):
            self.busy_replies = max(0, self.busy_replies - 1)
            self._busy_sent += 1
            return Result.BUSY, 0
        g.accept(q, p.time - g.last_time, now)
        g.last_time = p.time
        self._points_accepted += 1
        return Result.SUCCESS, 0


def _wait_forever() -> None:
    """Block until KeyboardInterrupt."""
    while True:
        time.sleep(1.0)


def main(argv: list[str] | None = None) -> int:
    """Run the emulator until Ctrl-C (`atconsole emulate motoros --help`)."""
    parser = argparse.ArgumentParser(prog="atconsole emulate motoros", description=__doc__)
    parser.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    parser.add_argument("--motion-port", type=int, default=50240, help="motion server port")
    parser.add_argument("--state-port", type=int, default=50241, help="state server port")
    parser.add_argument(
        "--byte-order",
        choices=BYTE_ORDERS,
        default="little",
        help="little (DX100/DX200/YRC1000) or big (FS100)",
    )
    parser.add_argument("--groups", type=int, default=1, help="control groups (1..4)")
    parser.add_argument("--servo-on", action="store_true", help="start with servos on")
    parser.add_argument(
        "--initial-positions",
        default=None,
        help="comma-separated joint angles (rad) to start at (default: all 0)",
    )
    args = parser.parse_args(argv)
    initial = None
    if args.initial_positions:
        try:
            initial = [float(v) for v in args.initial_positions.split(",")]
        except ValueError:
            parser.error(f"--initial-positions: not numbers: {args.initial_positions!r}")
    emulator = MotorosEmulator(
        host=args.host,
        motion_port=args.motion_port,
        state_port=args.state_port,
        byte_order=args.byte_order,
        group_count=args.groups,
        servo_on=args.servo_on,
        initial_positions=initial,
    )
    emulator.start()
    try:
        _wait_forever()
    except KeyboardInterrupt:
        logger.info("emulator stopping")
    finally:
        emulator.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
