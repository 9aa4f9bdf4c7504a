"""MotorosArm against MotorosEmulator over real loopback sockets (no transport mocks)."""

from __future__ import annotations

import math
import random
import socket
import threading
import time
from collections.abc import Callable, Iterator

import pytest

from drivers.arm import motoros_emulator
from drivers.arm.arm import JointTarget
from drivers.arm.motoros_arm import MotorosArm
from drivers.arm.motoros_config import MotorosConfig
from drivers.arm.motoros_emulator import MotorosEmulator
from drivers.arm.motoros_protocol import (
    Command,
    FrameReader,
    InvalidSubcode,
    JointFeedback,
    JointTrajPtFull,
    MotoMotionCtrl,
    MotoMotionReply,
    NotReadySubcode,
    ProtocolError,
    Result,
    encode,
)
from drivers.errors import DriverConfigError, DriverError
from drivers.registry import build_driver
from sim.arm_limits import SDA5F_LIMITS, JointLimits

Q0 = (0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7)


def wait_for(predicate: Callable[[], bool], timeout: float = 1.0, what: str = "condition") -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        time.sleep(0.005)


def make_arm(emu: MotorosEmulator, **overrides) -> MotorosArm:
    return MotorosArm(
        MotorosConfig(
            host="127.0.0.1",
            motion_port=emu.motion_port,
            state_port=emu.state_port,
            byte_order=emu.byte_order,
            **overrides,
        )
    )


def points(emu: MotorosEmulator) -> list[JointTrajPtFull]:
    return [m for m in emu.requests if isinstance(m, JointTrajPtFull)]


def commands(emu: MotorosEmulator) -> list[int]:
    return [m.command for m in emu.requests if isinstance(m, MotoMotionCtrl)]


def offset(q: tuple[float, ...], dq: float, joint: int = 0) -> tuple[float, ...]:
    return tuple(v + dq if i == joint else v for i, v in enumerate(q))


@pytest.fixture
def emu() -> Iterator[MotorosEmulator]:
    emulator = MotorosEmulator(motion_port=0, state_port=0, initial_positions=Q0).start()
    yield emulator
    emulator.stop()


@pytest.fixture
def arm(emu: MotorosEmulator) -> Iterator[MotorosArm]:
    driver = make_arm(emu)
    driver.connect()
    yield driver
    driver.disconnect()


# -- connection and streaming ---------------------------------------------------------------


@pytest.mark.parametrize("order", ["little", "big"])
def test_connect_and_read_feedback(order: str) -> None:
    with MotorosEmulator(
        motion_port=0, state_port=0, byte_order=order, initial_positions=Q0
    ) as emulator:
        with make_arm(emulator) as driver:
            state = driver.read_state()
            assert state.positions == pytest.approx(Q0, abs=1e-6)
            assert state.velocities == (0.0,) * 7
            assert time.monotonic() - state.stamp < 0.2
            assert driver.is_connected
            wait_for(lambda: driver.stats.status_frames > 0, what="a ROBOT_STATUS")
            assert not driver.read_state().servo_on


def test_stream_short_trajectory_reaches_feedback(arm: MotorosArm, emu: MotorosEmulator) -> None:
    goal = Q0
    for i in range(1, 11):
        goal = offset(Q0, 0.01 * i)
        arm.send_joint_target(JointTarget(goal))
    wait_for(lambda: abs(arm.read_state().positions[0] - goal[0]) < 1e-5, what="feedback at goal")
    assert emu.status().servo_on and emu.status().traj_mode

    sent = points(emu)
    assert sent[0].sequence == 0 and sent[0].time == 0.0
    assert sent[0].positions[:7] == pytest.approx(Q0, abs=1e-6)
    accepted = {p.sequence: p for p in sent}  # BUSY resends repeat a sequence
    assert sorted(accepted) == list(range(11))
    times = [accepted[s].time for s in range(11)]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    for s in range(1, 11):  # finite-difference velocities
        p, prev = accepted[s], accepted[s - 1]
        expected = (p.positions[0] - prev.positions[0]) / (p.time - prev.time)
        assert p.velocities[0] == pytest.approx(expected, rel=1e-3)
        assert p.velocities[1:7] == pytest.approx((0.0,) * 6, abs=1e-5)  # f32 rounding of Q0
    assert arm.trajectory_time == pytest.approx(times[-1], abs=1e-6)


def test_explicit_times(arm: MotorosArm, emu: MotorosEmulator) -> None:
    arm.send_joint_target(JointTarget(offset(Q0, 0.01), time_from_start=0.05))
    assert arm.trajectory_time == pytest.approx(0.05)
    with pytest.raises(DriverError, match="must be after the previous point"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.02), time_from_start=0.05))
    with pytest.raises(DriverError, match="too fast"):
        arm.send_joint_target(JointTarget(offset(Q0, 1.0), time_from_start=0.06))
    with pytest.raises(DriverError, match="not finite"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.02), time_from_start=math.inf))
    arm.send_joint_target(JointTarget(offset(Q0, 0.02), time_from_start=0.1))
    assert [p.time for p in points(emu) if p.sequence == 2][-1] == pytest.approx(0.1)


def test_busy_storm_is_resent_until_accepted(arm: MotorosArm, emu: MotorosEmulator) -> None:
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))
    emu.busy_replies = 30
    arm.send_joint_target(JointTarget(offset(Q0, 0.02)))
    assert emu.busy_replies == 0
    assert arm.stats.busy_retries >= 30
    assert sum(p.sequence == 2 for p in points(emu)) >= 31


def test_busy_forever_times_out(emu: MotorosEmulator) -> None:
    with make_arm(emu, busy_timeout=0.1) as driver:
        driver.send_joint_target(JointTarget(offset(Q0, 0.01)))
        emu.busy_replies = 10**9
        with pytest.raises(DriverError, match="still BUSY after 0.1 s"):
            driver.send_joint_target(JointTarget(offset(Q0, 0.02)))
        assert driver.is_connected  # not a link fault: the caller may retry or stop


def test_stop_starts_a_new_trajectory(arm: MotorosArm, emu: MotorosEmulator) -> None:
    arm.send_joint_target(JointTarget(offset(Q0, 0.05)))
    arm.stop()
    assert Command.STOP_MOTION in commands(emu)
    assert not emu.status().in_motion
    arm.send_joint_target(JointTarget(offset(Q0, 0.06)))
    assert [p.sequence for p in points(emu)].count(0) == 2


def test_stop_interrupts_a_busy_wait(arm: MotorosArm, emu: MotorosEmulator) -> None:
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))
    emu.busy_replies = 10**9
    errors: list[BaseException] = []

    def send() -> None:
        try:
            arm.send_joint_target(JointTarget(offset(Q0, 0.02)))
        except DriverError as e:
            errors.append(e)

    sender = threading.Thread(target=send)
    sender.start()
    time.sleep(0.05)
    t0 = time.monotonic()
    arm.stop()
    assert time.monotonic() - t0 < 0.5
    sender.join(timeout=1.0)
    assert len(errors) == 1 and "stop() requested" in str(errors[0])


# -- link failures --------------------------------------------------------------------------


def test_motion_peer_killed_mid_stream(arm: MotorosArm, emu: MotorosEmulator) -> None:
    for i in range(1, 4):
        arm.send_joint_target(JointTarget(offset(Q0, 0.01 * i)))
    emu.drop_clients("motion")
    with pytest.raises(DriverError, match="motion link fault"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.04)))
    assert arm.fault is not None and not arm.is_connected
    with pytest.raises(DriverError, match="faulted .* call reconnect"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.05)))
    assert not emu.status().in_motion
    arm.stop()  # does not raise: the closed socket already stopped motion
    arm.reconnect()
    assert arm.is_connected
    arm.send_joint_target(JointTarget(offset(Q0, 0.05)))
    assert [p.sequence for p in points(emu)][-2:] == [0, 1]


def test_motion_peer_killed_during_busy_wait(arm: MotorosArm, emu: MotorosEmulator) -> None:
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))
    emu.busy_replies = 10**9
    threading.Timer(0.05, emu.drop_clients, args=("motion",)).start()
    with pytest.raises(DriverError, match="motion link fault"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.02)))
    assert not arm.is_connected and not emu.status().in_motion


def test_controller_gone_raises_and_disconnect_is_quick(emu: MotorosEmulator) -> None:
    driver = make_arm(emu)
    driver.connect()
    driver.send_joint_target(JointTarget(offset(Q0, 0.01)))
    emu.stop()
    with pytest.raises(DriverError):
        driver.send_joint_target(JointTarget(offset(Q0, 0.02)))
    with pytest.raises(DriverError):
        driver.reconnect()
    t0 = time.monotonic()
    driver.disconnect()
    assert time.monotonic() - t0 < 1.5


def test_state_link_reconnects(arm: MotorosArm, emu: MotorosEmulator) -> None:
    emu.drop_clients("state")
    wait_for(lambda: arm.stats.state_reconnects == 1, what="state reconnect")
    after = time.monotonic()
    assert arm.wait_for_state(after, timeout=0.5).stamp > after
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))


def test_state_garbage_counted_and_ignored(arm: MotorosArm, emu: MotorosEmulator) -> None:
    rng = random.Random(7)
    emu.inject_state_garbage(bytes(rng.randrange(256) for _ in range(500)))
    wait_for(lambda: arm.stats.garbled_bytes > 0, what="garbled bytes counted")
    after = time.monotonic()
    assert arm.wait_for_state(after, timeout=0.5).positions == pytest.approx(Q0, abs=1e-6)
    assert arm.is_connected
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))


def test_non_finite_feedback_is_ignored(arm: MotorosArm, emu: MotorosEmulator) -> None:
    bad = JointFeedback(group_no=0, valid_fields=6, positions=(math.nan,) * 7)
    emu.inject_state_garbage(encode(bad))
    wait_for(lambda: arm.stats.bad_feedback == 1, what="bad feedback counted")
    assert all(math.isfinite(q) for q in arm.read_state().positions)


def test_garbled_motion_reply_latches_fault_without_motion(
    arm: MotorosArm, emu: MotorosEmulator
) -> None:
    emu.garble_next_reply()
    with pytest.raises(DriverError, match="garbled reply") as info:
        arm.send_joint_target(JointTarget(offset(Q0, 0.05)))
    assert isinstance(info.value.__cause__, ProtocolError)
    assert arm.stats.protocol_errors == 1
    wait_for(lambda: emu.status().motion_clients == 0, what="motion socket closed")
    status = emu.status()
    assert status.points_accepted == 0 and not status.in_motion
    assert status.positions[0] == pytest.approx(Q0)


def test_motion_garbage_on_emulator_side_is_skipped(emu: MotorosEmulator) -> None:
    with socket.create_connection(("127.0.0.1", emu.motion_port), timeout=1.0) as sock:
        sock.sendall(b"\x13\x37" * 50 + encode(MotoMotionCtrl(0, 9, Command.CHECK_MOTION_READY)))
        reply = read_reply(sock)
    assert reply.sequence == 9 and reply.result == Result.FAILURE
    assert emu.status().garbled_bytes == 100


# -- refusals -------------------------------------------------------------------------------


def test_stale_feedback_refuses_motion(arm: MotorosArm, emu: MotorosEmulator) -> None:
    emu.pause_state_push(True)
    time.sleep(0.25)
    with pytest.raises(DriverError, match="ms old"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.01)))
    assert points(emu) == []
    emu.pause_state_push(False)
    arm.wait_for_state(time.monotonic(), timeout=0.5)
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))


def test_alarm_refuses_motion_until_reset(arm: MotorosArm, emu: MotorosEmulator) -> None:
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))
    emu.inject_alarm(4100)
    with pytest.raises(DriverError, match="ALARM|alarm"):  # reply or status, whichever first
        arm.send_joint_target(JointTarget(offset(Q0, 0.02)))
    wait_for(lambda: arm.read_state().alarm, what="alarm in ROBOT_STATUS")
    assert arm.read_state().error_code == 4100
    with pytest.raises(DriverError, match="alarm 4100 active"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.02)))
    arm.reset_alarm()
    wait_for(lambda: not arm.read_state().alarm, what="alarm cleared")
    arm.send_joint_target(JointTarget(offset(Q0, 0.02)))  # re-enables (servo on, traj mode)
    assert emu.status().servo_on


def test_alarm_blocks_enable(emu: MotorosEmulator) -> None:
    emu.inject_alarm(4321)
    with make_arm(emu) as driver:
        with pytest.raises(DriverError, match="START_TRAJ_MODE refused: ALARM"):
            driver.enable()


def test_servo_off_refuses_point(arm: MotorosArm, emu: MotorosEmulator) -> None:
    arm.send_joint_target(JointTarget(offset(Q0, 0.01)))
    emu.set_servo(False)
    with pytest.raises(DriverError, match="NOT_READY"):
        arm.send_joint_target(JointTarget(offset(Q0, 0.02)))


def test_no_auto_enable(emu: MotorosEmulator) -> None:
    with make_arm(emu, auto_enable=False) as driver:
        with pytest.raises(DriverError, match="call enable"):
            driver.send_joint_target(JointTarget(offset(Q0, 0.01)))
        driver.enable()
        driver.send_joint_target(JointTarget(offset(Q0, 0.01)))


@pytest.mark.parametrize(
    ("positions", "match"),
    [
        (offset(Q0, math.nan), "not finite"),
        (offset(Q0, math.inf, joint=3), "not finite"),
        (offset(Q0, 3.5), r"S=3.6000 rad \(accepted -1.5700..2.9671\)"),
        (Q0[:6], "has 6 joint positions, expected 7"),
    ],
    ids=["nan", "inf", "out_of_limits", "too_few_joints"],
)
def test_invalid_target_raises_and_sends_nothing(
    arm: MotorosArm, emu: MotorosEmulator, positions, match: str
) -> None:
    with pytest.raises(DriverError, match=match):
        arm.send_joint_target(JointTarget(positions))
    assert points(emu) == []


def test_not_connected_refuses() -> None:
    driver = MotorosArm(MotorosConfig(host="127.0.0.1", motion_port=1, state_port=1))
    with pytest.raises(DriverError, match="no joint feedback"):
        driver.read_state()
    with pytest.raises(DriverError, match="unreachable"):
        driver.connect()
    assert not driver.is_connected


def test_byte_order_mismatch_fails_connect() -> None:
    with MotorosEmulator(motion_port=0, state_port=0, byte_order="big") as emulator:
        driver = MotorosArm(
            MotorosConfig(
                host="127.0.0.1",
                motion_port=emulator.motion_port,
                state_port=emulator.state_port,
                byte_order="little",
                connect_timeout=0.3,
                reply_timeout=0.3,
            )
        )
        with pytest.raises(DriverError, match="byte_order='little'"):
            driver.connect()
        assert not driver.is_connected


def test_disconnect_leaves_controller_safe(emu: MotorosEmulator) -> None:
    with make_arm(emu) as driver:
        for i in range(1, 4):
            driver.send_joint_target(JointTarget(offset(Q0, 0.02 * i)))
        assert emu.status().servo_on
    status = emu.status()
    assert not status.servo_on and not status.traj_mode and not status.in_motion
    assert commands(emu)[-3:] == [Command.STOP_MOTION, Command.STOP_TRAJ_MODE, Command.STOP_SERVOS]
    assert not driver.is_connected
    driver.disconnect()  # idempotent


def test_multi_group_controller_uses_configured_group() -> None:
    with MotorosEmulator(motion_port=0, state_port=0, group_count=2) as emulator:
        with make_arm(emulator, group=1) as driver:
            driver.send_joint_target(JointTarget((0.05,) + (0.0,) * 6))
            wait_for(lambda: driver.read_state().positions[0] > 0.049, what="group 1 moved")
            assert emulator.status().positions[0] == (0.0,) * 7
            assert driver.stats.protocol_errors == 0  # JOINT_FEEDBACK_EX decoded fine


# -- emulator fidelity, checked with a raw client --------------------------------------------


def read_reply(sock: socket.socket, order: str = "little") -> MotoMotionReply:
    reader = FrameReader(order)  # type: ignore[arg-type]
    while True:
        for msg in reader.feed(sock.recv(4096)):
            if isinstance(msg, MotoMotionReply):
                return msg


def test_emulator_checks_points() -> None:
    # An increment queue of 0.1 s: a 0.5 s segment holds the point slot until 0.1 s before its
    # end (MotoROS1's queue task blocks while the queue is full).
    with MotorosEmulator(
        motion_port=0, state_port=0, initial_positions=Q0, queue_size=25
    ) as emulator:
        with socket.create_connection(("127.0.0.1", emulator.motion_port), timeout=1.0) as sock:

            def request(msg) -> tuple[int, int]:
                sock.sendall(encode(msg))
                reply = read_reply(sock)
                return reply.result, reply.subcode

            def point(seq: int, t: float, q, v=(0.0,) * 7, fields: int = 7) -> tuple[int, int]:
                return request(JointTrajPtFull(0, seq, fields, t, q, v))

            assert point(0, 0.0, Q0) == (Result.NOT_READY, NotReadySubcode.SERVO_OFF)
            assert request(MotoMotionCtrl(0, 1, Command.START_TRAJ_MODE)) == (Result.SUCCESS, 0)
            assert point(1, 0.1, Q0) == (Result.INVALID, InvalidSubcode.SEQUENCE)
            assert point(0, 0.0, offset(Q0, 0.01)) == (
                Result.INVALID,
                InvalidSubcode.DATA_START_POS,
            )
            assert point(0, 0.0, Q0, fields=2) == (Result.INVALID, InvalidSubcode.DATA_INSUFFICIENT)
            assert point(0, 0.0, Q0) == (Result.SUCCESS, 0)
            assert point(1, 0.0, Q0) == (Result.INVALID, InvalidSubcode.DATA_TIME)
            assert point(1, 0.1, Q0, v=(9.0,) * 7) == (Result.INVALID, InvalidSubcode.DATA_SPEED)
            assert point(1, 0.1, offset(Q0, 5.0)) == (Result.INVALID, InvalidSubcode.DATA_POSITION)
            assert point(1, 0.5, offset(Q0, 0.2)) == (Result.SUCCESS, 0)
            assert point(2, 1.0, offset(Q0, 0.3)) == (Result.BUSY, 0)  # the slot is taken
            time.sleep(0.45)  # point 1's last increments are queued: the slot is free
            assert point(2, 1.0, offset(Q0, 0.3)) == (Result.SUCCESS, 0)
            assert point(3, 1.5, offset(Q0, 0.4)) == (Result.BUSY, 0)  # point 2 holds it
            assert request(MotoMotionCtrl(0, 2, Command.STOP_TRAJ_MODE))[0] == Result.FAILURE
            assert request(MotoMotionCtrl(0, 3, Command.STOP_MOTION)) == (Result.SUCCESS, 0)
            assert request(MotoMotionCtrl(0, 4, 123)) == (Result.INVALID, InvalidSubcode.COMMAND)
            assert not emulator.status().in_motion


def test_emulator_takes_a_stream_of_points_within_an_interpolation_period() -> None:
    """With MotoROS1's 200-period queue, short points are taken as fast as they come: a point
    is BUSY only until the queue task's next poll (4 ms), not until the one before is played."""
    with MotorosEmulator(motion_port=0, state_port=0, initial_positions=Q0) as emulator:
        with socket.create_connection(("127.0.0.1", emulator.motion_port), timeout=1.0) as sock:

            def request(msg) -> tuple[int, int]:
                sock.sendall(encode(msg))
                reply = read_reply(sock)
                return reply.result, reply.subcode

            emulator.set_servo(True)
            assert request(MotoMotionCtrl(0, 1, Command.START_TRAJ_MODE)) == (Result.SUCCESS, 0)
            v = (0.0,) * 7
            assert request(JointTrajPtFull(0, 0, 7, 0.0, Q0, v)) == (Result.SUCCESS, 0)
            accepted_after = []
            for seq in range(1, 7):  # 6 points of 0.1 s: 0.6 s of motion (the queue holds 0.8)
                sent = time.monotonic()
                q = offset(Q0, 0.01 * seq)
                while request(JointTrajPtFull(0, seq, 7, 0.1 * seq, q, v))[0] == Result.BUSY:
                    time.sleep(0.001)
                accepted_after.append(time.monotonic() - sent)
            assert max(accepted_after) < 0.05, accepted_after  # none waited for a segment
            time.sleep(0.01)  # the last one is taken at the queue task's next poll
            assert emulator.status().in_motion
            segments = emulator.executed_segments()
            assert len(segments) == 6  # queued back to back, each from the one before's end
            for before, after in zip(segments, segments[1:], strict=False):
                assert after.start == before.end
                assert after.t0 == pytest.approx(before.t0 + before.duration)


def test_emulator_interpolates_within_velocity_limits() -> None:
    with MotorosEmulator(motion_port=0, state_port=0, servo_on=True) as emulator:
        with socket.create_connection(("127.0.0.1", emulator.motion_port), timeout=1.0) as sock:
            sock.sendall(encode(MotoMotionCtrl(0, 1, Command.START_TRAJ_MODE)))
            read_reply(sock)
            sock.sendall(encode(JointTrajPtFull(0, 0, 7, 0.0, (0.0,) * 7)))
            assert read_reply(sock).result == Result.SUCCESS
            t0 = time.monotonic()
            # asks 1 rad on T in 1 ms; T may move 6.1 rad/s, so it takes ~0.16 s
            sock.sendall(
                encode(JointTrajPtFull(0, 1, 7, 0.001, (0.0,) * 6 + (1.0,), (0.0,) * 6 + (6.0,)))
            )
            assert read_reply(sock).result == Result.SUCCESS
            time.sleep(0.05)
            moved = emulator.status().positions[0][6]
            elapsed = time.monotonic() - t0
            assert 0.0 < moved <= SDA5F_LIMITS.velocity[6] * elapsed + 1e-6


def test_emulator_main_runs_until_interrupted(monkeypatch: pytest.MonkeyPatch) -> None:
    def interrupt() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(motoros_emulator, "_wait_forever", interrupt)
    assert (
        motoros_emulator.main(["--motion-port", "0", "--state-port", "0", "--byte-order", "big"])
        == 0
    )
    with pytest.raises(SystemExit):
        motoros_emulator.main(["--byte-order", "middle"])


# -- configuration --------------------------------------------------------------------------


def test_registry_builds_motoros_arm() -> None:
    driver = build_driver(
        "arm",
        {
            "type": "motoros",
            "host": "10.0.0.2",
            "byte_order": "big",
            "group": 1,
            "reply_timeout": 0.5,
        },
    )
    assert isinstance(driver, MotorosArm)
    assert driver.config.byte_order == "big" and driver.config.group == 1
    assert driver.limits == SDA5F_LIMITS


def test_config_limits_override() -> None:
    cfg = MotorosConfig.from_mapping(
        {
            "host": "h",
            "limits": {"lower": [-1.0] * 7, "upper": [1.0] * 7, "velocity": [0.5] * 7},
        }
    )
    assert isinstance(cfg.limits, JointLimits) and cfg.limits.velocity == (0.5,) * 7


@pytest.mark.parametrize(
    ("config", "match"),
    [
        ({"host": "h", "port": 1}, "unknown motoros arm config keys"),
        ({"motion_port": 1}, "needs 'host'"),
        ({"host": ""}, "host '' invalid"),
        ({"host": "h", "byte_order": "middle"}, "byte_order 'middle' invalid"),
        ({"host": "h", "motion_port": 70000}, "motion_port 70000 invalid"),
        ({"host": "h", "group": 4}, "group 4 invalid"),
        ({"host": "h", "joint_count": 6}, "joint_count 6 must match"),
        ({"host": "h", "max_feedback_age": 0}, "max_feedback_age 0 invalid"),
        ({"host": "h", "velocity_scale": 2.0}, "velocity_scale 2.0 invalid"),
        ({"host": "h", "limits": {"lower": [0.0]}}, "limits invalid"),
    ],
)
def test_config_errors(config: dict, match: str) -> None:
    with pytest.raises(DriverConfigError, match=match):
        MotorosConfig.from_mapping(config)


def test_limits_errors() -> None:
    with pytest.raises(ValueError, match="not below upper"):
        JointLimits(("a",), (1.0,), (0.0,), (1.0,))
    with pytest.raises(ValueError, match="must be > 0"):
        JointLimits(("a",), (0.0,), (1.0,), (0.0,))
    assert SDA5F_LIMITS.velocity[6] == pytest.approx(6.10)
