"""MotoROS1 simple_message wire format: message dataclasses, encode/decode, frame splitter.

Frame: i32 length (bytes after the length field), i32 msg_type, i32 comm_type, i32 reply_type,
then a fixed-size body. All i32/f32, little-endian on DX100/DX200/YRC1000, big-endian on FS100.
Layouts follow ros-industrial/motoman `motoman_driver/MotoPlus/SimpleMessage.h`.
"""

from __future__ import annotations

import enum
import struct
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

from drivers.errors import DriverError

ByteOrder = Literal["little", "big"]
BYTE_ORDERS: tuple[str, ...] = ("little", "big")
MAX_JOINTS = 10
"""Joint slots in every pos/vel/acc array (ROS_MAX_JOINT); unused slots are 0."""
MAX_GROUPS = 4
"""Control-group slots in JOINT_FEEDBACK_EX (MOT_MAX_GR)."""
HEADER_SIZE = 12
"""msg_type + comm_type + reply_type, counted in the length prefix."""


class ProtocolError(DriverError):
    """Bytes that are not a valid simple_message frame (bad length, type or size)."""


class MsgType(enum.IntEnum):
    ROBOT_STATUS = 13
    JOINT_TRAJ_PT_FULL = 14
    JOINT_FEEDBACK = 15
    MOTO_MOTION_CTRL = 2001
    MOTO_MOTION_REPLY = 2002
    MOTO_JOINT_FEEDBACK_EX = 2017


class CommType(enum.IntEnum):
    INVALID = 0
    TOPIC = 1
    SERVICE_REQUEST = 2
    SERVICE_REPLY = 3


class ReplyType(enum.IntEnum):
    INVALID = 0
    SUCCESS = 1
    FAILURE = 2


class Command(enum.IntEnum):
    CHECK_MOTION_READY = 200101
    CHECK_QUEUE_CNT = 200102
    STOP_MOTION = 200111
    START_SERVOS = 200112
    STOP_SERVOS = 200113
    RESET_ALARM = 200114
    START_TRAJ_MODE = 200121
    STOP_TRAJ_MODE = 200122
    DISCONNECT = 200130


class Result(enum.IntEnum):
    """MOTO_MOTION_REPLY result (SUCCESS doubles as TRUE, FAILURE as FALSE)."""

    SUCCESS = 0
    BUSY = 1
    FAILURE = 2
    INVALID = 3
    ALARM = 4
    NOT_READY = 5
    MP_FAILURE = 6


class InvalidSubcode(enum.IntEnum):
    UNSPECIFIED = 3000
    MSGSIZE = 3001
    MSGHEADER = 3002
    MSGTYPE = 3003
    GROUPNO = 3004
    SEQUENCE = 3005
    COMMAND = 3006
    DATA = 3010
    DATA_START_POS = 3011
    DATA_POSITION = 3012
    DATA_SPEED = 3013
    DATA_ACCEL = 3014
    DATA_INSUFFICIENT = 3015
    DATA_TIME = 3016
    DATA_TOOLNO = 3017


class NotReadySubcode(enum.IntEnum):
    UNSPECIFIED = 5000
    ALARM = 5001
    ERROR = 5002
    ESTOP = 5003
    NOT_PLAY = 5004
    NOT_REMOTE = 5005
    SERVO_OFF = 5006
    HOLD = 5007
    NOT_STARTED = 5008
    WAITING_ROS = 5009
    SKILLSEND = 5010
    PFL_ACTIVE = 5011


class ValidFields(enum.IntFlag):
    TIME = 1
    POSITION = 2
    VELOCITY = 4
    ACCELERATION = 8


def _joints(values: Sequence[float], name: str) -> tuple[float, ...]:
    """Pad `values` with zeros to MAX_JOINTS floats."""
    out = tuple(float(v) for v in values)
    if len(out) > MAX_JOINTS:
        raise ValueError(f"{name} has {len(out)} values, at most {MAX_JOINTS} accepted")
    return out + (0.0,) * (MAX_JOINTS - len(out))


def _zeros() -> tuple[float, ...]:
    return (0.0,) * MAX_JOINTS


@dataclass(frozen=True)
class RobotStatus:
    """ROBOT_STATUS (13) topic. Tri-states: -1 unknown, 0 false, 1 true; mode 1 teach, 2 play."""

    MSG_TYPE: ClassVar[MsgType] = MsgType.ROBOT_STATUS
    drives_powered: int = -1
    e_stopped: int = -1
    error_code: int = 0
    in_error: int = -1
    in_motion: int = -1
    mode: int = -1
    motion_possible: int = -1
    comm_type: int = CommType.TOPIC
    reply_type: int = ReplyType.INVALID


@dataclass(frozen=True)
class JointTrajPtFull:
    """JOINT_TRAJ_PT_FULL (14) request: one trajectory point of one group.

    `time` in s from the trajectory start; `positions` rad, `velocities` rad/s,
    `accelerations` rad/s^2, each padded to MAX_JOINTS; `valid_fields` says which are set.
    """

    MSG_TYPE: ClassVar[MsgType] = MsgType.JOINT_TRAJ_PT_FULL
    group_no: int
    sequence: int
    valid_fields: int
    time: float
    positions: tuple[float, ...] = field(default_factory=_zeros)
    velocities: tuple[float, ...] = field(default_factory=_zeros)
    accelerations: tuple[float, ...] = field(default_factory=_zeros)
    comm_type: int = CommType.SERVICE_REQUEST
    reply_type: int = ReplyType.INVALID

    def __post_init__(self) -> None:
        for name in ("positions", "velocities", "accelerations"):
            object.__setattr__(self, name, _joints(getattr(self, name), name))


@dataclass(frozen=True)
class JointFeedback:
    """JOINT_FEEDBACK (15) topic: `positions` rad, `velocities` rad/s of one group."""

    MSG_TYPE: ClassVar[MsgType] = MsgType.JOINT_FEEDBACK
    group_no: int
    valid_fields: int
    time: float = 0.0
    positions: tuple[float, ...] = field(default_factory=_zeros)
    velocities: tuple[float, ...] = field(default_factory=_zeros)
    accelerations: tuple[float, ...] = field(default_factory=_zeros)
    comm_type: int = CommType.TOPIC
    reply_type: int = ReplyType.INVALID

    def __post_init__(self) -> None:
        for name in ("positions", "velocities", "accelerations"):
            object.__setattr__(self, name, _joints(getattr(self, name), name))


@dataclass(frozen=True)
class JointFeedbackEx:
    """MOTO_JOINT_FEEDBACK_EX (2017) topic: feedback of several groups in one frame.

    Always MAX_GROUPS slots on the wire; `groups` holds the first `number_of_valid_groups`.
    """

    MSG_TYPE: ClassVar[MsgType] = MsgType.MOTO_JOINT_FEEDBACK_EX
    groups: tuple[JointFeedback, ...]
    comm_type: int = CommType.TOPIC
    reply_type: int = ReplyType.INVALID

    def __post_init__(self) -> None:
        if len(self.groups) > MAX_GROUPS:
            raise ValueError(f"{len(self.groups)} groups, at most {MAX_GROUPS} accepted")


@dataclass(frozen=True)
class MotoMotionCtrl:
    """MOTO_MOTION_CTRL (2001) request: a `Command` for a group; `data` unused by MotoROS."""

    MSG_TYPE: ClassVar[MsgType] = MsgType.MOTO_MOTION_CTRL
    group_no: int
    sequence: int
    command: int
    data: tuple[float, ...] = field(default_factory=_zeros)
    comm_type: int = CommType.SERVICE_REQUEST
    reply_type: int = ReplyType.INVALID

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", _joints(self.data, "data"))


@dataclass(frozen=True)
class MotoMotionReply:
    """MOTO_MOTION_REPLY (2002): `result` (a Result) and `subcode` for `command`.

    `command` is the Command answered, or the message type (14) for a trajectory point.
    """

    MSG_TYPE: ClassVar[MsgType] = MsgType.MOTO_MOTION_REPLY
    group_no: int
    sequence: int
    command: int
    result: int
    subcode: int = 0
    data: tuple[float, ...] = field(default_factory=_zeros)
    comm_type: int = CommType.SERVICE_REPLY
    reply_type: int = ReplyType.SUCCESS

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", _joints(self.data, "data"))


Message = (
    RobotStatus
    | JointTrajPtFull
    | JointFeedback
    | JointFeedbackEx
    | MotoMotionCtrl
    | MotoMotionReply
)

_J = f"{MAX_JOINTS}f"
_BODY_FORMATS: dict[MsgType, str] = {
    MsgType.ROBOT_STATUS: "7i",
    MsgType.JOINT_TRAJ_PT_FULL: f"3if{_J}{_J}{_J}",
    MsgType.JOINT_FEEDBACK: f"2if{_J}{_J}{_J}",
    MsgType.MOTO_MOTION_CTRL: f"3i{_J}",
    MsgType.MOTO_MOTION_REPLY: f"5i{_J}",
    MsgType.MOTO_JOINT_FEEDBACK_EX: "i" + f"2if{_J}{_J}{_J}" * MAX_GROUPS,
}
_ENDIAN = {"little": "<", "big": ">"}
_STRUCTS: dict[tuple[str, MsgType], struct.Struct] = {
    (order, t): struct.Struct(_ENDIAN[order] + "4i" + fmt)
    for order in BYTE_ORDERS
    for t, fmt in _BODY_FORMATS.items()
}
FRAME_LENGTHS: dict[MsgType, int] = {
    t: struct.calcsize("<" + fmt) + HEADER_SIZE for t, fmt in _BODY_FORMATS.items()
}
"""Value of the length prefix for each message type (bytes after the prefix)."""
_FEEDBACK_SLOT = 3 + 3 * MAX_JOINTS
_COMM_TYPES = frozenset(int(c) for c in CommType)
_REPLY_TYPES = frozenset(int(r) for r in ReplyType)
_SUBCODES = {codes: frozenset(int(c) for c in codes) for codes in (InvalidSubcode, NotReadySubcode)}


def _struct(msg_type: MsgType, byte_order: str) -> struct.Struct:
    if byte_order not in _ENDIAN:
        raise ValueError(f"byte order {byte_order!r} unknown (accepted: {BYTE_ORDERS})")
    return _STRUCTS[(byte_order, msg_type)]


def _feedback_fields(m: JointFeedback) -> tuple[float, ...]:
    return (m.group_no, m.valid_fields, m.time, *m.positions, *m.velocities, *m.accelerations)


def _body(msg: Message) -> tuple[float, ...]:
    if isinstance(msg, RobotStatus):
        return (
            msg.drives_powered,
            msg.e_stopped,
            msg.error_code,
            msg.in_error,
            msg.in_motion,
            msg.mode,
            msg.motion_possible,
        )
    if isinstance(msg, JointTrajPtFull):
        return (
            msg.group_no,
            msg.sequence,
            msg.valid_fields,
            msg.time,
            *msg.positions,
            *msg.velocities,
            *msg.accelerations,
        )
    if isinstance(msg, JointFeedback):
        return _feedback_fields(msg)
    if isinstance(msg, JointFeedbackEx):
        empty = JointFeedback(group_no=0, valid_fields=0)
        slots = list(msg.groups) + [empty] * (MAX_GROUPS - len(msg.groups))
        return (len(msg.groups), *(v for g in slots for v in _feedback_fields(g)))
    if isinstance(msg, MotoMotionCtrl):
        return (msg.group_no, msg.sequence, msg.command, *msg.data)
    if isinstance(msg, MotoMotionReply):
        return (msg.group_no, msg.sequence, msg.command, msg.result, msg.subcode, *msg.data)
    raise TypeError(f"cannot encode {type(msg).__name__}")


def encode(msg: Message, byte_order: ByteOrder = "little") -> bytes:
    """Whole frame (length prefix included) for `msg`."""
    msg_type = msg.MSG_TYPE
    try:
        return _struct(msg_type, byte_order).pack(
            FRAME_LENGTHS[msg_type], msg_type, msg.comm_type, msg.reply_type, *_body(msg)
        )
    except struct.error as e:
        raise ValueError(f"cannot encode {type(msg).__name__}: {e}") from e


def _feedback_from(v: Sequence[float]) -> JointFeedback:
    j = MAX_JOINTS
    return JointFeedback(
        group_no=int(v[0]),
        valid_fields=int(v[1]),
        time=v[2],
        positions=tuple(v[3 : 3 + j]),
        velocities=tuple(v[3 + j : 3 + 2 * j]),
        accelerations=tuple(v[3 + 2 * j : 3 + 3 * j]),
    )


def _build(msg_type: MsgType, comm: int, reply: int, v: tuple[Any, ...]) -> Message:
    """The message of `msg_type` from its body `v` as struct unpacked it (ints and floats)."""
    j = MAX_JOINTS
    if msg_type is MsgType.ROBOT_STATUS:
        return RobotStatus(
            drives_powered=v[0],
            e_stopped=v[1],
            error_code=v[2],
            in_error=v[3],
            in_motion=v[4],
            mode=v[5],
            motion_possible=v[6],
            comm_type=comm,
            reply_type=reply,
        )
    if msg_type is MsgType.JOINT_TRAJ_PT_FULL:
        return JointTrajPtFull(
            group_no=v[0],
            sequence=v[1],
            valid_fields=v[2],
            time=v[3],
            positions=v[4 : 4 + j],
            velocities=v[4 + j : 4 + 2 * j],
            accelerations=v[4 + 2 * j : 4 + 3 * j],
            comm_type=comm,
            reply_type=reply,
        )
    if msg_type is MsgType.JOINT_FEEDBACK:
        fb = _feedback_from(v)
        return JointFeedback(
            fb.group_no,
            fb.valid_fields,
            fb.time,
            fb.positions,
            fb.velocities,
            fb.accelerations,
            comm_type=comm,
            reply_type=reply,
        )
    if msg_type is MsgType.MOTO_JOINT_FEEDBACK_EX:
        count = v[0]
        if not 0 <= count <= MAX_GROUPS:
            raise ProtocolError(
                f"JOINT_FEEDBACK_EX claims {count} groups (accepted: 0..{MAX_GROUPS})"
            )
        groups = tuple(
            _feedback_from(v[1 + i * _FEEDBACK_SLOT : 1 + (i + 1) * _FEEDBACK_SLOT])
            for i in range(count)
        )
        return JointFeedbackEx(groups, comm_type=comm, reply_type=reply)
    if msg_type is MsgType.MOTO_MOTION_CTRL:
        return MotoMotionCtrl(v[0], v[1], v[2], v[3:], comm_type=comm, reply_type=reply)
    return MotoMotionReply(v[0], v[1], v[2], v[3], v[4], v[5:], comm_type=comm, reply_type=reply)


def describe_result(result: int, subcode: int = 0) -> str:
    """Readable form of a MOTO_MOTION_REPLY result, e.g. "INVALID (DATA_START_POS 3011)"."""
    try:
        name = Result(result).name
    except ValueError:
        name = f"result {result}"
    if subcode == 0:
        return name
    for codes in (InvalidSubcode, NotReadySubcode):
        if subcode in _SUBCODES[codes]:
            return f"{name} ({codes(subcode).name} {subcode})"
    return f"{name} (subcode {subcode})"


def check_header(length: int, msg_type: int, comm_type: int, reply_type: int) -> MsgType:
    """Return the MsgType of a frame header, or raise ProtocolError saying what is wrong."""
    try:
        known = MsgType(msg_type)
    except ValueError:
        raise ProtocolError(
            f"unknown msg_type {msg_type} (accepted: {[int(t) for t in MsgType]})"
        ) from None
    if length != FRAME_LENGTHS[known]:
        raise ProtocolError(f"{known.name} frame length {length}, expected {FRAME_LENGTHS[known]}")
    if comm_type not in _COMM_TYPES:
        raise ProtocolError(f"comm_type {comm_type} invalid (accepted: 0..3)")
    if reply_type not in _REPLY_TYPES:
        raise ProtocolError(f"reply_type {reply_type} invalid (accepted: 0..2)")
    return known


def decode(buf: bytes, byte_order: ByteOrder = "little") -> Message:
    """Decode exactly one whole frame (length prefix included); raise ProtocolError otherwise."""
    if byte_order not in _ENDIAN:
        raise ValueError(f"byte order {byte_order!r} unknown (accepted: {BYTE_ORDERS})")
    if len(buf) < 4 + HEADER_SIZE:
        raise ProtocolError(f"frame of {len(buf)} bytes is shorter than the 16-byte header")
    header = struct.unpack_from(_ENDIAN[byte_order] + "4i", buf)
    msg_type = check_header(*header)
    s = _struct(msg_type, byte_order)
    if len(buf) != s.size:
        raise ProtocolError(f"{msg_type.name} frame is {len(buf)} bytes, expected {s.size}")
    values = s.unpack(buf)
    return _build(msg_type, values[2], values[3], values[4:])


class FrameReader:
    """Splits a byte stream into messages, keeping partial frames between `feed` calls.

    A header that is not a known, correctly sized frame is garbage: it is counted
    (`garbled_bytes`, `errors`, `last_error`) and skipped byte by byte until a valid header
    lines up again. With `strict=True`, `feed` raises ProtocolError instead and drops what it
    buffered (framing is lost: the caller should close the link).
    """

    def __init__(self, byte_order: ByteOrder = "little", strict: bool = False) -> None:
        if byte_order not in _ENDIAN:
            raise ValueError(f"byte order {byte_order!r} unknown (accepted: {BYTE_ORDERS})")
        self.byte_order: ByteOrder = byte_order
        self.strict = strict
        self._header = struct.Struct(_ENDIAN[byte_order] + "4i")
        self._buf = bytearray()
        self.garbled_bytes = 0
        self.errors = 0
        self.frames = 0
        self.last_error: ProtocolError | None = None
        self._in_garbage = False

    @property
    def buffered(self) -> int:
        """Bytes held waiting for the rest of a frame."""
        return len(self._buf)

    def feed(self, data: bytes) -> list[Message]:
        """Add received bytes; return the messages completed by them, in order."""
        self._buf += data
        out: list[Message] = []
        buf = self._buf
        pos = 0
        while len(buf) - pos >= 4 + HEADER_SIZE:
            header = self._header.unpack_from(buf, pos)
            try:
                msg_type = check_header(*header)
            except ProtocolError as e:
                if self.strict:
                    self._buf = bytearray()
                    self.errors += 1
                    self.last_error = e
                    raise
                if not self._in_garbage:
                    self.errors += 1
                    self.last_error = e
                    self._in_garbage = True
                self.garbled_bytes += 1
                pos += 1
                continue
            size = 4 + header[0]
            if len(buf) - pos < size:
                break
            s = _struct(msg_type, self.byte_order)
            values = s.unpack_from(buf, pos)
            pos += size
            try:
                out.append(_build(msg_type, values[2], values[3], values[4:]))
            except ProtocolError as e:
                self.errors += 1
                self.last_error = e
                if self.strict:
                    self._buf = bytearray()
                    raise
                continue
            self._in_garbage = False
            self.frames += 1
        del buf[:pos]
        return out
