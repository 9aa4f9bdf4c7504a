"""halt()/resume() and command deadlines on every moving driver: the simulated arm and hand,
MotorosArm against its emulator over TCP, ModbusHand against its emulator over a pty."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator

import pytest

from drivers.arm.arm import JointTarget
from drivers.arm.motoros_arm import MotorosArm
from drivers.arm.motoros_config import MotorosConfig
from drivers.arm.motoros_emulator import MotorosEmulator
from drivers.arm.sim_arm import SimArm, SimArmConfig
from drivers.errors import DriverError, MotionHaltedError, TargetExpiredError
from drivers.hand.hand import PulseCommand
from drivers.hand.modbus_emulator import DHandEmulator
from drivers.hand.modbus_hand import ModbusHand
from drivers.hand.modbus_hand_config import ModbusHandConfig
from drivers.hand.sim_hand import SimHand, SimHandConfig

Q0 = (0.1, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7)
FAR = (0.6, -0.2, 0.3, -0.4, 0.5, -0.6, 0.7)


def wait_until(predicate, timeout: float = 2.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.002)
    return predicate()


# -- simulated devices ------------------------------------------------------------------------


def test_sim_arm_halt_stops_in_place_and_refuses_until_resumed() -> None:
    with SimArm(SimArmConfig(initial_positions=Q0, velocity_scale=0.2)) as arm:
        arm.send_joint_target(JointTarget(FAR))
        assert wait_until(lambda: arm.read_state().positions[0] > Q0[0] + 0.01)
        arm.halt()
        stopped = arm.wait_for_state(time.monotonic(), 0.5).positions
        assert Q0[0] < stopped[0] < FAR[0] and arm.halted
        with pytest.raises(MotionHaltedError, match="halted"):
            arm.send_joint_target(JointTarget(FAR, time_from_start=1.0))
        assert arm.wait_for_state(time.monotonic() + 0.02, 0.5).positions == stopped
        arm.resume()
        arm.send_joint_target(JointTarget(FAR))
        assert wait_until(lambda: arm.read_state().positions[0] > stopped[0] + 0.01)


def test_sim_arm_refuses_an_expired_target() -> None:
    with SimArm(SimArmConfig(initial_positions=Q0)) as arm:
        with pytest.raises(TargetExpiredError, match="expired"):
            arm.send_joint_target(JointTarget(FAR, deadline=time.monotonic() - 0.001))
        assert arm.trajectory_time == 0.0 and not arm.read_state().in_motion


def test_sim_hand_halt_freezes_the_fingers_and_refuses_until_resumed() -> None:
    with SimHand(SimHandConfig(full_stroke_s=1.0)) as hand:
        hand.send_pulses(PulseCommand(3000, 0, 0, 0, 0, 0, 0))
        assert wait_until(lambda: hand.read_state().pulses[0] > 100)
        hand.halt()
        held = hand.wait_for_state(time.monotonic(), 0.5).pulses[0]
        assert 100 <= held < 3000
        with pytest.raises(MotionHaltedError):
            hand.send_pulses(PulseCommand(0, 0, 0, 0, 0, 0, 0))
        hand.resume()
        expired = PulseCommand.from_sequence([0] * 7, deadline=time.monotonic() - 1e-3)
        with pytest.raises(TargetExpiredError):
            hand.send_pulses(expired)
        assert hand.wait_for_state(time.monotonic() + 0.02, 0.5).pulses[0] == held


# -- MotoROS --------------------------------------------------------------------------------


@pytest.fixture
def emu() -> Iterator[MotorosEmulator]:
    with MotorosEmulator(motion_port=0, state_port=0, initial_positions=Q0) as emulator:
        yield emulator


@pytest.fixture
def motoros(emu: MotorosEmulator) -> Iterator[MotorosArm]:
    arm = MotorosArm(MotorosConfig(host="127.0.0.1", motion_port=emu.motion_port,
                                   state_port=emu.state_port))  # fmt: skip
    with arm:
        yield arm


def _near(dq: float) -> tuple[float, ...]:
    return (Q0[0] + dq, *Q0[1:])


def test_motoros_halt_abandons_a_busy_wait_and_nothing_is_sent_after_it(
    motoros: MotorosArm, emu: MotorosEmulator
) -> None:
    motoros.send_joint_target(JointTarget(_near(0.01)))
    emu.busy_replies = 10**9
    errors: list[BaseException] = []

    def send() -> None:
        try:
            motoros.send_joint_target(JointTarget(_near(0.02)))
        except DriverError as e:
            errors.append(e)

    sender = threading.Thread(target=send)
    sender.start()
    assert wait_until(lambda: emu.status().busy_replies_sent > 3)
    t0 = time.monotonic()
    motoros.halt()
    assert time.monotonic() - t0 < 0.5
    sender.join(timeout=1.0)
    assert len(errors) == 1 and isinstance(errors[0], MotionHaltedError)
    sent = motoros.stats.point_frames_sent
    assert emu.status().points_received == sent and not emu.status().in_motion
    with pytest.raises(MotionHaltedError):
        motoros.send_joint_target(JointTarget(_near(0.02)))
    assert motoros.stats.point_frames_sent == sent == emu.status().points_received
    emu.busy_replies = 0
    motoros.resume()
    motoros.send_joint_target(JointTarget(_near(0.02)))  # a new trajectory: sequence 0, 1
    assert emu.status().points_received == sent + 2


def test_motoros_busy_retries_never_outlive_the_deadline(
    motoros: MotorosArm, emu: MotorosEmulator
) -> None:
    motoros.send_joint_target(JointTarget(_near(0.01)))
    emu.busy_replies = 10**9
    deadline = time.monotonic() + 0.05
    with pytest.raises(TargetExpiredError, match="expired"):
        motoros.send_joint_target(JointTarget(_near(0.02), deadline=deadline))
    raised_at = time.monotonic()
    assert raised_at - deadline < 0.05  # the last retry was due before the deadline
    assert motoros.stats.points_expired == 1 and motoros.stats.busy_retries > 3
    assert emu.status().points_received == motoros.stats.point_frames_sent
    assert motoros.is_connected  # dropping a late point is not a fault
    emu.busy_replies = 0
    motoros.send_joint_target(JointTarget(_near(0.02)))


def test_motoros_refuses_an_expired_target_without_sending(
    motoros: MotorosArm, emu: MotorosEmulator
) -> None:
    with pytest.raises(TargetExpiredError):
        motoros.send_joint_target(JointTarget(_near(0.02), deadline=time.monotonic() - 1e-3))
    assert emu.status().points_received == 0


# -- Modbus hand ----------------------------------------------------------------------------


@pytest.fixture
def dhand() -> Iterator[DHandEmulator]:
    with DHandEmulator(pulse_rate=60000.0, seed=1) as emulator:
        yield emulator


def _modbus_hand(emulator: DHandEmulator, rate: float) -> ModbusHand:
    return ModbusHand(ModbusHandConfig(port=emulator.port, max_rate_hz=rate, timeout_s=0.03,
                                       retries=1))  # fmt: skip


def test_modbus_halt_drops_the_unsent_command_and_refuses(dhand: DHandEmulator) -> None:
    with _modbus_hand(dhand, rate=5.0) as hand:
        hand.send_pulses(PulseCommand(100, 0, 0, 0, 0, 0, 0))
        hand.flush()
        hand.send_pulses(PulseCommand(900, 0, 0, 0, 0, 0, 0))  # waits for the 5 Hz period
        hand.halt()
        writes = dhand.stats.target_writes
        with pytest.raises(MotionHaltedError):
            hand.send_pulses(PulseCommand(900, 0, 0, 0, 0, 0, 0))
        hand.flush(timeout=1.0)
        assert dhand.targets()[0] == 100 and dhand.stats.target_writes == writes
        hand.resume()
        hand.send_pulses(PulseCommand(900, 0, 0, 0, 0, 0, 0))
        hand.flush(timeout=1.0)
        assert dhand.targets()[0] == 900


def test_modbus_drops_a_command_whose_deadline_passed_in_the_queue(dhand: DHandEmulator) -> None:
    with _modbus_hand(dhand, rate=5.0) as hand:
        hand.send_pulses(PulseCommand(100, 0, 0, 0, 0, 0, 0))
        hand.flush()
        late = PulseCommand.from_sequence([900] + [0] * 6, deadline=time.monotonic() + 0.02)
        hand.send_pulses(late)  # its turn comes ~200 ms later, after its deadline
        hand.flush(timeout=1.0)
        assert hand.stats.expired == 1 and dhand.targets()[0] == 100
