"""Axis Studio BVH broadcast: codec golden bytes, round trips, UDP receiver, replay, BVH files."""

from __future__ import annotations

import socket
import struct
import threading
import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from drivers.errors import DriverConfigError, DriverError
from drivers.glove import (
    AxisStudioGlove,
    AxisStudioGloveConfig,
    BvhFileError,
    BvhPacket,
    GloveFrame,
    GlovePacketError,
    SimGlove,
    SimGloveConfig,
    axis_studio_sender,
    bvh_file,
    frame_from_packet,
    make_demo_bvh,
)
from drivers.glove import axis_skeleton as sk
from drivers.glove import axis_studio_protocol as proto
from drivers.glove.axis_studio_sender import BvhReplaySender
from drivers.glove.sim_glove import finger_euler_from_bvh
from drivers.registry import build_driver

GOLDEN_BINARY = bytes.fromhex(
    "ffdd 00000101 0300 00 00 00000000"
    "4176617461723030" + "00" * 24 + "05000000" + "00" * 12 + "ffee"
    "0000803f 000020c0 00000000"
)


@pytest.fixture(scope="module")
def demo() -> bvh_file.BvhFile:
    return bvh_file.read(bvh_file.default_demo_bvh_path())


@pytest.fixture
def receiver():
    glove = AxisStudioGlove(AxisStudioGloveConfig(host="127.0.0.1", port=0))
    glove.connect()
    yield glove
    glove.disconnect()


def small_packet(**kw) -> BvhPacket:
    args = dict(
        avatar_index=0,
        avatar_name="Avatar00",
        frame_index=5,
        values=[1.0, -2.5, 0.0],
        with_disp=False,
        with_ref=False,
    )
    return BvhPacket(**{**args, **kw})


def skeleton_packet(euler_by_joint: dict[int, tuple[float, float, float]], **kw) -> BvhPacket:
    """A 59-joint packet (no displacement) with given Y, X, Z angles (deg) at some joints."""
    values = np.zeros(sk.broadcast_value_count(False, False), dtype=np.float32)
    starts = sk.rotation_offsets(False, False)
    for joint, angles in euler_by_joint.items():
        values[starts[joint] : starts[joint] + 3] = angles
    return small_packet(values=values, **kw)


def wait_until(predicate, timeout: float = 1.0) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        time.sleep(0.002)


# -- codec -----------------------------------------------------------------------------------------
def test_golden_binary_packet():
    assert proto.encode_binary(small_packet()) == GOLDEN_BINARY
    packet = proto.decode_binary(GOLDEN_BINARY)
    assert (packet.avatar_index, packet.avatar_name, packet.frame_index) == (0, "Avatar00", 5)
    assert packet.values.tolist() == [1.0, -2.5, 0.0]
    assert packet.version == (1, 1, 0, 0) and not packet.with_disp and not packet.with_ref


def test_binary_header_field_offsets():
    data = proto.encode_binary(
        small_packet(frame_index=0x01020304, avatar_index=7, with_disp=True, with_ref=True)
    )
    assert proto.HEADER_SIZE == 64 and len(data) == 64 + 12
    assert data[0:2] == b"\xff\xdd" and data[62:64] == b"\xff\xee"
    assert struct.unpack_from("<H", data, 6)[0] == 3  # DataCount
    assert data[8] == 1 and data[9] == 1  # WithDisp, WithReference
    assert struct.unpack_from("<I", data, 10)[0] == 7  # AvatarIndex
    assert data[14:22] == b"Avatar00"
    assert struct.unpack_from("<I", data, 46)[0] == 0x01020304  # FrameIndex


def test_golden_string_packet():
    assert proto.encode_string(small_packet()) == b"0 Avatar00 1 -2.5 0 ||"
    (packet,) = proto.decode_string(b"3 Avatar03 1 -2.5 0 ||\r\n", frame_index=9)
    assert (packet.avatar_index, packet.avatar_name, packet.frame_index) == (3, "Avatar03", 9)
    assert packet.values.tolist() == [1.0, -2.5, 0.0]


def test_string_with_two_avatars_and_name_only():
    packets = proto.decode_string(b"0 A 1 2 3 || 1 B 4 5 6 ||")
    assert [p.avatar_name for p in packets] == ["A", "B"]
    (p,) = proto.decode_string(b"Solo 1 2 3 ||")
    assert (p.avatar_index, p.avatar_name) == (0, "Solo")


def test_string_flags_inferred_from_count():
    for disp, ref in ((False, False), (True, False), (False, True), (True, True)):
        values = np.zeros(sk.broadcast_value_count(disp, ref))
        (p,) = proto.decode_string(proto.encode_string(small_packet(values=values)))
        assert (p.with_disp, p.with_ref) == (disp, ref)


names = st.text(st.characters(min_codepoint=33, max_codepoint=126), min_size=1, max_size=31)
finite32 = st.floats(width=32, allow_nan=False, allow_infinity=False)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    st.integers(0, 2**32 - 1),
    names,
    st.integers(0, 2**32 - 1),
    st.lists(finite32, max_size=400),
    st.booleans(),
    st.booleans(),
)
def test_binary_round_trip(avatar, name, frame, values, disp, ref):
    packet = BvhPacket(avatar, name, frame, values, disp, ref, version=(1, 2, 3, 4))
    back = proto.decode_binary(proto.encode_binary(packet))
    assert (back.avatar_index, back.avatar_name, back.frame_index) == (avatar, name, frame)
    assert (back.with_disp, back.with_ref, back.version) == (disp, ref, (1, 2, 3, 4))
    np.testing.assert_array_equal(back.values, packet.values)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    st.integers(0, 10_000),
    names.filter(lambda n: not proto._is_number(n)),
    st.lists(finite32, min_size=1, max_size=400),
)
def test_string_round_trip(avatar, name, values):
    (back,) = proto.decode_string(
        proto.encode_string(BvhPacket(avatar, name, 0, values, False, False))
    )
    assert (back.avatar_index, back.avatar_name) == (avatar, name)
    np.testing.assert_array_equal(back.values, np.asarray(values, dtype=np.float32))


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (GOLDEN_BINARY[:40], "truncated"),
        (GOLDEN_BINARY[:-1], "truncated"),
        (GOLDEN_BINARY + b"\0\0\0\0", "oversized"),
        (GOLDEN_BINARY[:6] + struct.pack("<H", 5000) + GOLDEN_BINARY[8:], "oversized"),
        (GOLDEN_BINARY[:-4] + struct.pack("<f", float("nan")), "non_finite"),
        (GOLDEN_BINARY[:-4] + struct.pack("<f", float("inf")), "non_finite"),
        (b"\xff\xee" + GOLDEN_BINARY[2:], "bad_magic"),
        (GOLDEN_BINARY[:62] + b"\x00\x00" + GOLDEN_BINARY[64:], "bad_magic"),
        (b"\x00\x01garbage", "bad_magic"),
        (b"0 Avatar00 1 2 3", "truncated"),
        (b"0 Avatar00 1 nan 3 ||", "non_finite"),
        (b"0 Avatar00 1 x 3 ||", "malformed"),
        (b"0 1 2 3 ||", "malformed"),
        (b"0 Av\xe9 1 ||", "malformed"),
        (b"0 A " + b"1 " * 3000 + b"||", "oversized"),
    ],
)
def test_parser_rejects_bad_datagrams(data, reason):
    with pytest.raises(GlovePacketError) as info:
        proto.decode(data)
    assert info.value.reason == reason
    assert isinstance(info.value, DriverError) and isinstance(info.value, ValueError)


def test_encoder_rejects_bad_names():
    with pytest.raises(ValueError, match="at most 31"):
        proto.encode_binary(small_packet(avatar_name="x" * 40))
    with pytest.raises(ValueError, match="without spaces"):
        proto.encode_string(small_packet(avatar_name="two words"))


# -- skeleton and angle convention -----------------------------------------------------------------
def test_skeleton_layout():
    assert sk.JOINT_COUNT == 59
    assert sk.JOINT_NAMES[17:20] == ("RightHandThumb1", "RightHandThumb2", "RightHandThumb3")
    assert sk.JOINT_NAMES[20] == "RightInHandIndex" and sk.JOINT_NAMES[35] == "RightHandPinky3"
    assert sk.JOINT_NAMES[40] == "LeftHandThumb1" and sk.JOINT_NAMES[58] == "LeftHandPinky3"
    assert sk.PARENTS[17] == 16 and sk.PARENTS[20] == 16 and sk.PARENTS[21] == 20
    assert [sk.broadcast_value_count(d, r) for d, r in ((0, 0), (1, 0), (0, 1), (1, 1))] == [
        180, 354, 186, 360,
    ]  # fmt: skip
    assert sk.rotation_offsets(True, False)[17] == 6 * 17 + 3
    assert sk.rotation_offsets(False, False)[0] == 3
    assert sk.rotation_offsets(False, False)[17] == 6 + 3 * 16
    assert sk.rotation_offsets(False, True)[17] == 6 + 6 + 3 * 16


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YZX", "ZXY", "ZYX", "YXZ"])
def test_to_yxz_matches_scipy_intrinsic(order):
    rng = np.random.default_rng(3)
    angles = rng.uniform(-70, 70, (50, 3))
    expected = Rotation.from_euler(order, angles, degrees=True).as_euler("YXZ", degrees=True)
    np.testing.assert_allclose(sk.to_yxz(angles, order), expected, atol=1e-9)


def test_hand_angles_convention_and_mirror():
    euler = np.zeros((5, 3, 3))
    euler[1, :, 2] = (30, 60, 20)  # index flexion about z
    euler[0, 0] = (10, 25, 5)  # thumb1: y abduction, x rotation, z flexion
    theta, abduction, rotation = sk.hand_angles(euler, "YXZ", "right")
    np.testing.assert_allclose(np.degrees(theta[1]), (30, 60, 20))
    assert np.degrees(theta[0, 0]) == pytest.approx(5)
    assert np.degrees(abduction[0]) == pytest.approx(10)
    assert np.degrees(rotation) == pytest.approx(25)
    left_theta, left_abd, left_rot = sk.hand_angles(euler * (-1, 1, -1), "YXZ", "left")
    np.testing.assert_allclose(left_theta, theta)
    np.testing.assert_allclose(left_abd, abduction)
    assert left_rot == pytest.approx(rotation)
    with pytest.raises(ValueError, match="hand must be"):
        sk.hand_angles(euler, "YXZ", "middle")


def test_frame_from_packet_reads_the_right_hand_joints():
    packet = skeleton_packet({21: (4, 0, 40), 22: (0, 0, 70), 23: (0, 0, 35), 17: (12, 20, 8)})
    frame = frame_from_packet(packet, stamp=1.0)
    np.testing.assert_allclose(np.degrees(frame.theta_h[1]), (40, 70, 35), atol=1e-5)
    assert np.degrees(frame.abduction[1]) == pytest.approx(4, abs=1e-5)
    assert np.degrees(frame.thumb_abduction) == pytest.approx(12, abs=1e-5)
    assert np.degrees(frame.thumb_rotation) == pytest.approx(20, abs=1e-5)
    assert np.degrees(frame.theta_h[0, 0]) == pytest.approx(8, abs=1e-5)
    assert np.count_nonzero(frame.theta_h[2:]) == 0
    with pytest.raises(GlovePacketError, match="59-joint") as info:
        frame_from_packet(small_packet())
    assert info.value.reason == "layout"


def test_glove_frame_is_validated_and_read_only():
    frame = GloveFrame(np.zeros((5, 3)), np.zeros(5), 0.0, frame_index=1, stamp=10.0)
    assert frame.age(now=10.5) == pytest.approx(0.5)
    assert frame.theta_h.dtype == np.float64 and frame.finger("ring").shape == (3,)
    with pytest.raises(ValueError, match="read-only"):
        frame.theta_h[0, 0] = 1.0
    with pytest.raises(ValueError, match="shape"):
        GloveFrame(np.zeros((4, 3)), np.zeros(5), 0.0, 0, 0.0)
    with pytest.raises(ValueError, match="finite"):
        GloveFrame(np.full((5, 3), np.nan), np.zeros(5), 0.0, 0, 0.0)


# -- UDP receiver ------------------------------------------------------------------------------
def send_all(address, datagrams):
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
        for d in datagrams:
            sock.sendto(d, address)


def test_receiver_counts_and_drops_bad_datagrams(receiver):
    good = proto.encode_binary(skeleton_packet({21: (0, 0, 45)}, frame_index=1))
    nan = bytearray(good)
    nan[-4:] = struct.pack("<f", float("nan"))
    bad = [good[:50], good[:-8], good + b"\0" * 8, bytes(nan), b"\x12\x34" + good[2:], b"1 A 1 ||"]
    send_all(receiver.address, [good] + bad)
    wait_until(lambda: receiver.stats.received == 1 + len(bad))
    stats = receiver.stats
    assert stats.frames == 1
    assert stats.dropped == {
        "truncated": 2, "oversized": 1, "non_finite": 1, "bad_magic": 1, "layout": 1,
    }  # fmt: skip
    frame = receiver.latest_frame()
    assert frame.frame_index == 1 and np.degrees(frame.theta_h[1, 0]) == pytest.approx(45)
    assert frame.age() < 1.0


def test_receiver_reassembles_a_split_binary_frame(receiver):
    data = proto.encode_binary(
        small_packet(values=np.ones(sk.broadcast_value_count(True, False)), with_disp=True)
    )
    assert len(data) == 1480
    send_all(receiver.address, [data[:1024], data[1024:]])
    wait_until(lambda: receiver.stats.received == 2)
    assert receiver.stats.reassembled == 1 and receiver.stats.frames == 1


def test_receiver_selects_avatar(receiver):
    receiver.config = AxisStudioGloveConfig(host="127.0.0.1", port=0, avatar_index=2)
    assert receiver.handle_datagram(proto.encode_binary(skeleton_packet({}))) is None
    assert receiver.stats.dropped == {"other_avatar": 1}
    assert receiver.handle_datagram(proto.encode_binary(skeleton_packet({}, avatar_index=2)))


@pytest.mark.parametrize("fmt", ["binary", "string"])
def test_replay_sender_to_receiver_over_udp(demo, receiver, fmt):
    host, port = receiver.address
    sender = BvhReplaySender(demo, host, port, fmt=fmt, speed=10.0)
    start = 168  # inside the fist transition
    sent = []
    for i in range(start, start + 40):
        send_all((host, port), [sender.datagram(i)])
        sent.append(i)
    wait_until(lambda: receiver.stats.frames == len(sent))
    euler, order = finger_euler_from_bvh(demo)
    theta, _, _ = sk.hand_angles(euler[sent[-1]], order)
    np.testing.assert_allclose(receiver.latest_frame().theta_h, theta, atol=1e-5)
    if fmt == "binary":
        assert receiver.latest_frame().frame_index == sent[-1]
    assert receiver.stats.dropped == {}


def test_sender_paces_at_file_rate(demo, receiver):
    host, port = receiver.address
    sender = BvhReplaySender(demo, host, port, speed=4.0)  # 480 Hz
    t0 = time.monotonic()
    assert sender.run(max_frames=48) == 48
    assert 0.09 <= time.monotonic() - t0 < 0.5
    wait_until(lambda: receiver.stats.frames == 48)


def test_sender_main_loop_and_stop(tmp_path, demo, receiver):
    short = bvh_file.BvhFile(demo.joints, demo.frame_time, demo.motion[:12])
    path = tmp_path / "short.bvh"
    path.write_text(bvh_file.format_bvh(short))
    host, port = receiver.address
    argv = ["--bvh", str(path), "--host", host, "--port", str(port), "--format", "string"]
    assert axis_studio_sender.main([*argv, "--speed", "10"]) == 0
    wait_until(lambda: receiver.stats.frames == 12)
    assert axis_studio_sender.main(["--bvh", str(tmp_path / "none.bvh")]) == 2
    stop = threading.Event()
    looping = BvhReplaySender(short, host, port, loop=True, speed=10.0)
    thread = threading.Thread(target=looping.run, kwargs={"stop": stop})
    thread.start()
    wait_until(lambda: looping.sent > 14)  # went past the end of the file
    stop.set()
    thread.join(timeout=1)
    assert not thread.is_alive()


def test_sender_rejects_non_axis_files(demo):
    other = bvh_file.parse(
        "HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
        "End Site\n{\nOFFSET 0 1 0\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.01\n0 0 0\n"
    )
    with pytest.raises(BvhFileError, match="59-joint"):
        BvhReplaySender(other)
    with pytest.raises(ValueError, match="format"):
        BvhReplaySender(demo, fmt="xml")


def test_receiver_bind_failure_is_clear():
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as taken:
        taken.bind(("127.0.0.1", 0))
        port = taken.getsockname()[1]
        glove = AxisStudioGlove(AxisStudioGloveConfig(host="127.0.0.1", port=port))
        with pytest.raises(DriverError, match=f"cannot listen .*127.0.0.1:{port}"):
            glove.connect()
        assert not glove.is_connected


def test_registry_and_config_validation():
    glove = build_driver("glove", {"type": "axis_studio", "port": 0, "host": "127.0.0.1"})
    assert isinstance(glove, AxisStudioGlove) and glove.config.port == 0
    assert AxisStudioGloveConfig().port == 7004 and AxisStudioGloveConfig().host == "0.0.0.0"
    for bad, match in (
        ({"colour": 1}, "unknown"),
        ({"hand": "third"}, "hand"),
        ({"rotation_order": "XXY"}, "rotation_order"),
        ({"port": 70000}, "port"),
    ):
        with pytest.raises(DriverConfigError, match=match):
            build_driver("glove", {"type": "axis_studio", **bad})
    with pytest.raises(DriverConfigError, match="speed"):
        build_driver("glove", {"type": "replay", "speed": 0})
    with pytest.raises(DriverError, match="not connected"):
        _ = AxisStudioGlove().address


# -- BVH files, demo recording and replay glove ----------------------------------------------
def test_demo_generator_reproduces_committed_file(demo):
    path = bvh_file.default_demo_bvh_path()
    assert path.stat().st_size < 3_000_000
    fresh = bvh_file.parse(bvh_file.format_bvh(make_demo_bvh.generate()))
    assert fresh.joints == demo.joints and fresh.frame_time == demo.frame_time
    np.testing.assert_allclose(fresh.motion, demo.motion, atol=1.1e-3)


def test_demo_recording_content(demo):
    assert (
        demo.frame_rate == pytest.approx(120.0, abs=1e-3) and demo.joint_names() == sk.JOINT_NAMES
    )
    euler, order = finger_euler_from_bvh(demo)
    theta, _, _ = sk.hand_angles(euler, order)
    fist = round(2.2 * 120)  # inside the fist hold (1 s open + 1 s closing)
    np.testing.assert_allclose(np.degrees(theta[fist, 1:]), [[80, 95, 60]] * 4, atol=1.0)
    assert np.degrees(theta[60]).max() < 12  # open hand at the start
    after_fist = round(4.0 * 120)
    curls = [after_fist + np.argmax(theta[after_fist:, f, 1]) for f in range(5)]
    assert curls == sorted(curls)  # thumb, index, middle, ring, pinky curl in turn
    assert all(np.degrees(theta[c, f, 1]) > 40 for f, c in enumerate(curls))
    clean = np.radians(make_demo_bvh.pose_trajectory()[:, 3 * 1 + 1])  # index PIP, noiseless
    assert np.abs(np.diff(clean, 3)).max() < np.radians(0.05)  # minimum-jerk: smooth
    noise = np.degrees(theta[:, 1, 1] - clean).std()
    assert 0.1 < noise < 0.2  # the seeded sensor noise, 0.15 deg


def test_bvh_round_trip_and_errors(demo):
    text = bvh_file.format_bvh(demo)
    assert bvh_file.parse(text).joints == demo.joints
    motion_at = text.index("MOTION")
    header = text[:motion_at]
    cases = [
        (header, "no MOTION"),
        (header + "MOTION\nFrames: 2\nFrame Time: 0.01\n" + "0 " * 180 + "\n", "'Frames: 2' but 1"),
        (header + "MOTION\nFrames: 1\nFrame Time: 0.01\n" + "0 " * 179 + "\n", "180 values"),
        (header + "MOTION\nFrames: 1\nFrame Time: 0.01\n" + "nan " * 180 + "\n", "NaN"),
        (header + "MOTION\nFrames: 1\nFrame Time: 0\n" + "0 " * 180 + "\n", "Frame Time"),
        (
            header.replace("CHANNELS 3 Yrotation", "CHANNELS 3 Wrotation", 1) + "MOTION\n",
            "CHANNELS",
        ),
        ("HIERARCHY\nROOT Hips\n{\nOFFSET 0 0 0\nMOTION\nFrames: 0\nFrame Time: 0.1\n", "braces"),
    ]
    for bad, match in cases:
        with pytest.raises(BvhFileError, match=match):
            bvh_file.parse(bad)
    with pytest.raises(BvhFileError, match="cannot read"):
        bvh_file.read("/nonexistent/file.bvh")


def test_sim_glove_plays_at_file_rate(demo):
    glove = SimGlove(SimGloveConfig(loop=False))
    assert glove.latest_frame() is None
    with glove:
        t0 = glove._t0
        euler, order = finger_euler_from_bvh(demo)
        theta, _, _ = sk.hand_angles(euler, order)
        frame = glove.latest_frame(now=t0 + 100.5 / 120)
        assert frame.frame_index == 100
        np.testing.assert_allclose(frame.theta_h, theta[100])
        assert frame.stamp == pytest.approx(t0 + 100 / 120)
        end = glove.latest_frame(now=t0 + 1000.0)
        assert end.frame_index == demo.n_frames - 1
        assert glove.wait_for_frame(timeout=0.1).frame_index >= 0
    looping = build_driver("glove", {"type": "replay", "speed": 2.0})
    looping.connect()
    frame = looping.latest_frame(now=looping._t0 + (demo.n_frames + 10) / 240 + 1e-6)
    assert frame.frame_index == demo.n_frames + 10
    np.testing.assert_allclose(frame.theta_h, theta[10])
    looping.disconnect()
    with pytest.raises(DriverError, match="cannot replay"):
        SimGlove(SimGloveConfig(path="/nonexistent.bvh")).connect()


def test_wait_for_frame_times_out(receiver):
    with pytest.raises(DriverError, match="no glove frame within"):
        receiver.wait_for_frame(timeout=0.02)
