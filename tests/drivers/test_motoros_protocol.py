"""Tests of the MotoROS1 simple_message codec: golden bytes, round trips, frame splitting."""

from __future__ import annotations

import math
import random
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.arm.motoros_protocol import (
    FRAME_LENGTHS,
    Command,
    CommType,
    FrameReader,
    JointFeedback,
    JointFeedbackEx,
    JointTrajPtFull,
    MotoMotionCtrl,
    MotoMotionReply,
    MsgType,
    ProtocolError,
    ReplyType,
    Result,
    RobotStatus,
    ValidFields,
    decode,
    describe_result,
    encode,
)
from drivers.errors import DriverError

Z = "00000000"  # one zero i32/f32 word


def hexbytes(*words: str) -> bytes:
    """Bytes from hex words written by hand (spaces ignored)."""
    return bytes.fromhex("".join(words).replace(" ", ""))


# -- golden bytes, written from the SimpleMessage.h layout ---------------------------------

CTRL_CHECK_READY_LE = hexbytes(
    "40000000 d1070000 02000000 00000000",  # length 64, type 2001, request, reply invalid
    "00000000 01000000 a50d0300",  # group 0, sequence 1, command 200101
    Z * 10,  # data[10]
)
CTRL_CHECK_READY_BE = hexbytes(
    "00000040 000007d1 00000002 00000000",
    "00000000 00000001 00030da5",
    Z * 10,
)
TRAJ_PT_LE = hexbytes(
    "94000000 0e000000 02000000 00000000",  # length 148, type 14, request
    "01000000 03000000 07000000 0000003f",  # group 1, seq 3, time|pos|vel, time 0.5
    "0000803f 000000c0",
    Z * 8,  # pos = 1.0, -2.0, 0...
    "0000803e",
    Z * 9,  # vel = 0.25, 0...
    Z * 10,  # acc
)
TRAJ_PT_BE = hexbytes(
    "00000094 0000000e 00000002 00000000",
    "00000001 00000003 00000007 3f000000",
    "3f800000 c0000000",
    Z * 8,
    "3e800000",
    Z * 9,
    Z * 10,
)
TRAJ_PT = JointTrajPtFull(
    group_no=1, sequence=3, valid_fields=7, time=0.5, positions=(1.0, -2.0), velocities=(0.25,)
)
REPLY_BUSY_LE = hexbytes(
    "48000000 d2070000 03000000 01000000",  # length 72, type 2002, reply, success
    "00000000 05000000 0e000000 01000000 00000000",  # group 0, seq 5, cmd 14, BUSY, subcode 0
    Z * 10,
)
REPLY_BUSY_BE = hexbytes(
    "00000048 000007d2 00000003 00000001",
    "00000000 00000005 0000000e 00000001 00000000",
    Z * 10,
)
REPLY_BAD_START_LE = hexbytes(
    "48000000 d2070000 03000000 01000000",
    "00000000 00000000 0e000000 03000000 c30b0000",  # seq 0, INVALID, 3011
    Z * 10,
)
STATUS_LE = hexbytes(
    "28000000 0d000000 01000000 00000000",  # length 40, type 13, topic
    "01000000 00000000 00000000 00000000 01000000 02000000 01000000",
)
STATUS_BE = hexbytes(
    "00000028 0000000d 00000001 00000000",
    "00000001 00000000 00000000 00000000 00000001 00000002 00000001",
)
STATUS = RobotStatus(
    drives_powered=1, e_stopped=0, error_code=0, in_error=0, in_motion=1, mode=2, motion_possible=1
)
FEEDBACK_LE = hexbytes(
    "90000000 0f000000 01000000 00000000",  # length 144, type 15, topic
    "01000000 06000000",
    Z,  # group 1, pos|vel, time 0
    "0000c03f",
    Z * 9,  # pos = 1.5, 0...
    Z * 6,
    "000000bf",
    Z * 3,  # vel[6] = -0.5
    Z * 10,
)
FEEDBACK_BE = hexbytes(
    "00000090 0000000f 00000001 00000000",
    "00000001 00000006",
    Z,
    "3fc00000",
    Z * 9,
    Z * 6,
    "bf000000",
    Z * 3,
    Z * 10,
)
FEEDBACK = JointFeedback(
    group_no=1, valid_fields=6, positions=(1.5,), velocities=(0, 0, 0, 0, 0, 0, -0.5)
)


@pytest.mark.parametrize(
    ("msg", "little", "big"),
    [
        (
            MotoMotionCtrl(0, 1, Command.CHECK_MOTION_READY),
            CTRL_CHECK_READY_LE,
            CTRL_CHECK_READY_BE,
        ),
        (TRAJ_PT, TRAJ_PT_LE, TRAJ_PT_BE),
        (
            MotoMotionReply(0, 5, MsgType.JOINT_TRAJ_PT_FULL, Result.BUSY),
            REPLY_BUSY_LE,
            REPLY_BUSY_BE,
        ),
        (STATUS, STATUS_LE, STATUS_BE),
        (FEEDBACK, FEEDBACK_LE, FEEDBACK_BE),
    ],
    ids=["ctrl", "traj_pt_full", "reply", "robot_status", "joint_feedback"],
)
def test_golden_bytes_both_byte_orders(msg, little: bytes, big: bytes) -> None:
    assert encode(msg, "little") == little
    assert encode(msg, "big") == big
    assert decode(little, "little") == msg
    assert decode(big, "big") == msg


def test_golden_reply_invalid_start_position() -> None:
    reply = decode(REPLY_BAD_START_LE, "little")
    assert isinstance(reply, MotoMotionReply)
    assert (reply.result, reply.subcode) == (Result.INVALID, 3011)
    assert reply.comm_type == CommType.SERVICE_REPLY and reply.reply_type == ReplyType.SUCCESS
    assert describe_result(reply.result, reply.subcode) == "INVALID (DATA_START_POS 3011)"


def test_golden_joint_feedback_ex() -> None:
    slot0 = ["00000000 02000000", Z, "0000803f", Z * 9, Z * 10, Z * 10]  # group 0, pos[0]=1
    slot1 = ["01000000 02000000", Z, Z, "00000040", Z * 8, Z * 10, Z * 10]  # group 1, pos[1]=2
    empty = [Z * 33]
    frame = hexbytes(
        "20020000 e1070000 01000000 00000000", "02000000", *slot0, *slot1, *empty, *empty
    )
    assert len(frame) == 4 + FRAME_LENGTHS[MsgType.MOTO_JOINT_FEEDBACK_EX] == 548
    msg = decode(frame, "little")
    assert isinstance(msg, JointFeedbackEx)
    assert [g.group_no for g in msg.groups] == [0, 1]
    assert msg.groups[0].positions[0] == 1.0 and msg.groups[1].positions[1] == 2.0
    assert encode(msg, "little") == frame


def test_frame_lengths_match_the_controller_structs() -> None:
    # sizeof(SmHeader) + sizeof(body) as MotoROS sends them in the length prefix
    assert FRAME_LENGTHS == {
        MsgType.ROBOT_STATUS: 12 + 7 * 4,
        MsgType.JOINT_TRAJ_PT_FULL: 12 + 3 * 4 + 4 + 30 * 4,
        MsgType.JOINT_FEEDBACK: 12 + 2 * 4 + 4 + 30 * 4,
        MsgType.MOTO_MOTION_CTRL: 12 + 3 * 4 + 10 * 4,
        MsgType.MOTO_MOTION_REPLY: 12 + 5 * 4 + 10 * 4,
        MsgType.MOTO_JOINT_FEEDBACK_EX: 12 + 4 + 4 * (3 * 4 + 30 * 4),
    }


# -- errors ---------------------------------------------------------------------------------


def test_decode_rejects_malformed_frames() -> None:
    assert issubclass(ProtocolError, DriverError)
    with pytest.raises(ProtocolError, match="shorter than the 16-byte header"):
        decode(STATUS_LE[:10])
    with pytest.raises(ProtocolError, match="unknown msg_type 99"):
        decode(hexbytes("28000000 63000000 01000000 00000000") + STATUS_LE[16:])
    with pytest.raises(ProtocolError, match="ROBOT_STATUS frame length 44, expected 40"):
        decode(hexbytes("2c000000") + STATUS_LE[4:] + b"\0" * 4)
    with pytest.raises(ProtocolError, match="comm_type 9 invalid"):
        decode(STATUS_LE[:8] + hexbytes("09000000") + STATUS_LE[12:])
    with pytest.raises(ProtocolError, match="reply_type 7 invalid"):
        decode(STATUS_LE[:12] + hexbytes("07000000") + STATUS_LE[16:])
    with pytest.raises(ProtocolError, match="claims 7 groups"):
        decode(hexbytes("20020000 e1070000 01000000 00000000 07000000") + b"\0" * 528)


def test_decode_rejects_trailing_bytes() -> None:
    with pytest.raises(ProtocolError, match="ROBOT_STATUS frame is 48 bytes, expected 44"):
        decode(STATUS_LE + b"\x01\x02\x03\x04")


def test_encode_rejects_values_that_do_not_fit() -> None:
    with pytest.raises(ValueError, match="at most 10 accepted"):
        JointTrajPtFull(0, 1, 7, 0.0, positions=(0.0,) * 11)
    with pytest.raises(ValueError, match="cannot encode"):
        encode(MotoMotionCtrl(0, 2**31, Command.STOP_MOTION))
    with pytest.raises(ValueError, match="byte order 'middle' unknown"):
        encode(STATUS, "middle")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="byte order"):
        FrameReader("middle")  # type: ignore[arg-type]


def test_nan_passes_the_pure_codec_unchanged() -> None:
    msg = decode(encode(JointTrajPtFull(0, 1, 7, 0.1, positions=(math.nan,))))
    assert isinstance(msg, JointTrajPtFull) and math.isnan(msg.positions[0])


def test_describe_result() -> None:
    assert describe_result(Result.SUCCESS) == "SUCCESS"
    assert describe_result(Result.NOT_READY, 5006) == "NOT_READY (SERVO_OFF 5006)"
    assert describe_result(Result.ALARM, 4100) == "ALARM (subcode 4100)"
    assert describe_result(42) == "result 42"


# -- round trips ----------------------------------------------------------------------------

i32 = st.integers(-(2**31), 2**31 - 1)
f32 = st.floats(width=32, allow_nan=False)
joints = st.lists(f32, min_size=10, max_size=10).map(tuple)
orders = st.sampled_from(["little", "big"])


@settings(derandomize=True, max_examples=60, deadline=None)
@given(
    group=i32, seq=i32, valid=st.integers(0, 15), t=f32, q=joints, v=joints, a=joints, order=orders
)
def test_round_trip_traj_point(group, seq, valid, t, q, v, a, order) -> None:
    msg = JointTrajPtFull(group, seq, valid, t, q, v, a)
    assert decode(encode(msg, order), order) == msg


@settings(derandomize=True, max_examples=60, deadline=None)
@given(fields=st.lists(i32, min_size=5, max_size=5), data=joints, order=orders)
def test_round_trip_reply_and_ctrl(fields, data, order) -> None:
    reply = MotoMotionReply(*fields, data=data)
    assert decode(encode(reply, order), order) == reply
    ctrl = MotoMotionCtrl(*fields[:3], data=data)
    assert decode(encode(ctrl, order), order) == ctrl


@settings(derandomize=True, max_examples=60, deadline=None)
@given(fields=st.lists(i32, min_size=7, max_size=7), order=orders)
def test_round_trip_status(fields, order) -> None:
    msg = RobotStatus(*fields)
    assert decode(encode(msg, order), order) == msg


# -- frame splitter -------------------------------------------------------------------------

STREAM = [
    STATUS,
    FEEDBACK,
    MotoMotionReply(0, 1, Command.START_TRAJ_MODE, Result.SUCCESS),
    TRAJ_PT,
]


@pytest.mark.parametrize("order", ["little", "big"])
def test_frame_reader_byte_by_byte(order) -> None:
    data = b"".join(encode(m, order) for m in STREAM)
    reader = FrameReader(order)
    out = []
    for i in range(len(data)):
        out += reader.feed(data[i : i + 1])
    assert out == STREAM
    assert reader.buffered == 0 and reader.errors == 0 and reader.frames == len(STREAM)


@settings(derandomize=True, max_examples=40, deadline=None)
@given(cuts=st.lists(st.integers(0, 400), max_size=8), order=orders)
def test_frame_reader_any_split(cuts, order) -> None:
    data = b"".join(encode(m, order) for m in STREAM)
    points = sorted({min(c, len(data)) for c in cuts})
    chunks = [data[a:b] for a, b in zip([0, *points], [*points, len(data)], strict=True)]
    reader = FrameReader(order)
    out = [m for chunk in chunks for m in reader.feed(chunk)]
    assert out == STREAM


def test_frame_reader_keeps_partial_frame() -> None:
    reader = FrameReader()
    assert reader.feed(TRAJ_PT_LE[:100]) == []
    assert reader.buffered == 100
    assert reader.feed(TRAJ_PT_LE[100:]) == [TRAJ_PT]


def test_frame_reader_skips_garbage_and_resyncs() -> None:
    rng = random.Random(1234)
    garbage = bytes(rng.randrange(256) for _ in range(300))
    reader = FrameReader()
    out = reader.feed(garbage + STATUS_LE + garbage[:37] + FEEDBACK_LE)
    assert out == [STATUS, FEEDBACK]
    assert reader.garbled_bytes == 300 + 37
    assert reader.errors == 2
    assert isinstance(reader.last_error, ProtocolError)


def test_frame_reader_garbled_length_and_type() -> None:
    huge = struct.pack("<4i", 0x7FFFFFFF, MsgType.JOINT_FEEDBACK, 1, 0)
    wrong_type = struct.pack("<4i", 40, 77, 1, 0) + b"\0" * 28
    reader = FrameReader()
    assert reader.feed(huge + wrong_type + STATUS_LE) == [STATUS]
    assert reader.garbled_bytes == len(huge) + len(wrong_type)
    assert "frame length" in str(reader.last_error) or "msg_type" in str(reader.last_error)


def test_frame_reader_skips_unknown_message_type() -> None:
    ping = struct.pack("<4i", 12, 1, 2, 0)  # ROS_MSG_PING, not used by this driver
    reader = FrameReader()
    assert reader.feed(ping + STATUS_LE) == [STATUS]
    assert reader.errors == 1


def test_frame_reader_strict_raises_and_recovers() -> None:
    reader = FrameReader(strict=True)
    with pytest.raises(ProtocolError, match="unknown msg_type -1"):
        reader.feed(b"\xff" * 20)
    assert reader.buffered == 0
    assert reader.feed(STATUS_LE) == [STATUS]


def test_frame_reader_bad_body_counted_not_raised() -> None:
    bad_ex = hexbytes("20020000 e1070000 01000000 00000000 09000000") + b"\0" * 528
    reader = FrameReader()
    assert reader.feed(bad_ex + STATUS_LE) == [STATUS]
    assert reader.errors == 1
    with pytest.raises(ProtocolError, match="claims 9 groups"):
        FrameReader(strict=True).feed(bad_ex)


def test_valid_fields_flags() -> None:
    assert ValidFields.TIME | ValidFields.POSITION | ValidFields.VELOCITY == 7
    assert int(Command.START_TRAJ_MODE) == 200121 and int(Command.STOP_TRAJ_MODE) == 200122
