"""D-Hand 5ST driver vs the Modbus RTU emulator over a real pty; map and command codecs."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.errors import DriverConfigError, DriverError, TargetExpiredError
from drivers.hand import (
    ACTUATOR_NAMES,
    BusExpiredError,
    BusProtocolError,
    BusTimeoutError,
    BusUnpluggedError,
    HandFaultError,
    HandState,
    ModbusHand,
    ModbusHandConfig,
    PulseCommand,
    PulseCommandError,
    PulseRanges,
    RegisterMapError,
)
from drivers.hand import register_map as rmap
from drivers.hand.modbus_bus import ModbusBus
from drivers.hand.modbus_emulator import DHandEmulator
from drivers.registry import build_driver

REPO = Path(__file__).resolve().parents[2]


def crc16_modbus(data: bytes) -> bytes:
    """Reference CRC-16/MODBUS (poly 0xA001 reflected, init 0xFFFF), low byte first on the wire."""
    crc = 0xFFFF
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return bytes([crc & 0xFF, crc >> 8])


@pytest.fixture
def emulator():
    emu = DHandEmulator(pulse_rate=60000.0, seed=1).start()
    yield emu
    emu.stop()


def make_hand(emu: DHandEmulator, **overrides) -> ModbusHand:
    cfg = {"port": emu.port, "max_rate_hz": 500.0, "timeout_s": 0.03, "retries": 1, **overrides}
    return ModbusHand(ModbusHandConfig(**cfg))


def wait_for(predicate, timeout: float = 1.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.005)
    raise AssertionError("condition not reached in time")


# -- pulse command -----------------------------------------------------------------------------
def test_pulse_command_order_and_home():
    cmd = PulseCommand(1, 2, 3, 4, 5, 6, 7)
    assert cmd.as_tuple() == (1, 2, 3, 4, 5, 6, 7)
    assert PulseCommand.home().as_tuple() == (0,) * 7
    assert ACTUATOR_NAMES[5:] == ("thumb_yaw", "thumb_roll")


@pytest.mark.parametrize("bad", [1.5, True, "10", None])
def test_pulse_command_rejects_non_integers(bad):
    with pytest.raises(PulseCommandError, match="index_flex must be an integer"):
        PulseCommand(0, bad, 0, 0, 0, 0, 0)


@pytest.mark.parametrize(
    ("index", "value", "accepted"),
    [(0, 3001, "0..3000"), (4, -1, "0..3000"), (5, 1501, "0..1500"), (6, 99999, "0..1500")],
)
def test_pulse_command_rejects_out_of_range(index, value, accepted):
    values = [0] * 7
    values[index] = value
    with pytest.raises(
        PulseCommandError, match=f"{ACTUATOR_NAMES[index]} = {value} .*{accepted}"
    ) as info:
        PulseCommand.from_sequence(values)
    assert isinstance(info.value, ValueError) and isinstance(info.value, DriverError)


def test_pulse_command_wrong_length():
    with pytest.raises(PulseCommandError, match="has 7 values"):
        PulseCommand.from_sequence([0] * 6)


def test_pulse_ranges_validation():
    with pytest.raises(PulseCommandError, match="7"):
        PulseRanges(((0, 1),))
    with pytest.raises(PulseCommandError, match="min < max"):
        PulseRanges(((5, 5),) * 7)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    st.lists(st.integers(0, 3000), min_size=5, max_size=5),
    st.lists(st.integers(0, 1500), min_size=2, max_size=2),
)
def test_pulse_command_accepts_every_in_range_value(flex, thumb):
    assert PulseCommand.from_sequence(flex + thumb).as_tuple() == tuple(flex + thumb)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.integers(0, 6), st.one_of(st.integers(max_value=-1), st.integers(min_value=3001)))
def test_pulse_command_rejects_every_out_of_range_value(index, value):
    values = [0] * 7
    values[index] = value
    with pytest.raises(PulseCommandError):
        PulseCommand.from_sequence(values)


def test_hand_state_lengths_checked():
    with pytest.raises(ValueError, match="7 entries"):
        HandState(pulses=(0,) * 6, alarm=(False,) * 7, moving=(False,) * 7, stamp=0.0)


# -- register map ----------------------------------------------------------------------------
def _raw_map() -> dict:
    return yaml.safe_load(rmap.default_register_map_path().read_text())


def test_default_map_loads():
    m = rmap.load()
    assert m.port.baudrate == 115200 and (m.port.bytesize, m.port.parity, m.port.stopbits) == (
        8,
        "N",
        1,
    )
    assert [a.name for a in m.actuators] == list(ACTUATOR_NAMES)
    assert m.pulse_ranges().limits == ((0, 3000),) * 5 + ((0, 1500),) * 2
    assert m.home_pulses() == (0,) * 7
    assert m.slave_ids() == (1,)  # one station for the seven axes
    assert "not public" in rmap.default_register_map_path().read_text()


def _expect_map_error(raw, match):
    with pytest.raises(RegisterMapError, match=match):
        rmap.from_mapping(raw)


def test_map_missing_keys():
    raw = _raw_map()
    del raw["actuators"]["ring_flex"]["status_register"]
    _expect_map_error(raw, "ring_flex is missing keys: status_register")
    raw = _raw_map()
    del raw["coils"]
    _expect_map_error(raw, "missing keys: coils")
    raw = _raw_map()
    del raw["actuators"]["pinky_flex"]
    _expect_map_error(raw, "missing keys: pinky_flex")


def test_map_overlapping_registers():
    raw = _raw_map()
    raw["actuators"]["index_flex"]["target_register"] = 0x9901  # inside the thumb's target
    _expect_map_error(raw, "overlapping registers on slave 1")
    raw = _raw_map()
    raw["actuators"]["thumb_flex"]["status_register"] = 0x9001  # inside the 2-word position
    _expect_map_error(raw, "overlapping registers on slave 1")


@pytest.mark.parametrize(
    ("path", "value", "match"),
    [
        (("actuators", "thumb_yaw", "pulse_range"), [1500, 0], "min < max"),
        (("actuators", "thumb_yaw", "pulse_range"), [0], r"\[min, max\]"),
        (("actuators", "thumb_yaw", "home"), 2000, "home must be an integer in 0..1500"),
        (("actuators", "thumb_yaw", "sign"), 2, "sign must be 1 or -1"),
        (("actuators", "thumb_yaw", "words"), 3, "words must be an integer in 1..2"),
        (("actuators", "thumb_yaw", "slave_id"), 0, "slave_id must be an integer in 1..247"),
        (("actuators", "thumb_yaw", "words"), 1, "does not fit 1 signed"),
        (("port", "parity"), "X", "parity must be one of"),
        (("status_bits", "alarm"), 12, "distinct"),
    ],
)
def test_map_bad_values(path, value, match):
    raw = _raw_map()
    section = raw
    for key in path[:-1]:
        section = section[key]
    section[path[-1]] = value
    if path[-1] == "words" and value == 1:
        section["pulse_range"] = [0, 40000]
    _expect_map_error(raw, match)


def test_map_unknown_actuator_and_bad_files(tmp_path):
    raw = _raw_map()
    raw["actuators"]["sixth_finger"] = raw["actuators"]["thumb_flex"]
    _expect_map_error(raw, "unknown actuators")
    with pytest.raises(RegisterMapError, match="cannot read"):
        rmap.load(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("port: [unclosed")
    with pytest.raises(RegisterMapError, match="not valid YAML"):
        rmap.load(bad)
    assert issubclass(RegisterMapError, DriverConfigError)


def test_counts_codec_golden():
    assert rmap.encode_counts(3000, 2) == [0x0000, 0x0BB8]
    assert rmap.encode_counts(-1, 2) == [0xFFFF, 0xFFFF]
    assert rmap.encode_counts(70000, 2) == [0x0001, 0x1170]
    assert rmap.encode_counts(-2, 1) == [0xFFFE]
    assert rmap.decode_counts([0xFFFF, 0xFFFE], 2) == -2
    with pytest.raises(ValueError, match="do not fit"):
        rmap.encode_counts(40000, 1)


@settings(max_examples=300, deadline=None, derandomize=True)
@given(
    st.integers(1, 2).flatmap(
        lambda w: st.tuples(st.just(w), st.integers(-(1 << (16 * w - 1)), (1 << (16 * w - 1)) - 1))
    )
)
def test_counts_codec_round_trip(word_and_value):
    words, value = word_and_value
    regs = rmap.encode_counts(value, words)
    assert all(0 <= r <= 0xFFFF for r in regs)
    assert rmap.decode_counts(regs, words) == value


# -- driver vs emulator over a pty -----------------------------------------------------------------
def test_golden_request_frames_on_the_wire(emulator):
    hand = make_hand(emulator)
    hand.connect()
    try:
        hand.send_pulses(PulseCommand(1000, 0, 0, 0, 0, 0, 0))
        hand.flush()
    finally:
        hand.disconnect()
    frames = list(emulator.frames)
    # connect: read the thumb's status word on station 1 (FC 3, 0x9002, 1 register), servo on (FC 5)
    assert frames[0] == bytes.fromhex("01 03 9002 0001") + crc16_modbus(
        bytes.fromhex("0103 9002 0001")
    )
    servo = bytes.fromhex("01 05 0403 FF00")
    assert frames[1] == servo + crc16_modbus(servo)
    # all seven targets in one FC 16 at 0x9900: 14 registers, 28 bytes, thumb = 1000 counts
    # (high word first), the others 0
    write = bytes.fromhex("01 10 9900 000E 1C 0000 03E8" + " 0000 0000" * 6)
    assert write + crc16_modbus(write) in frames


def test_command_reaches_targets_and_reads_back(emulator):
    target = PulseCommand(3000, 1500, 2999, 1, 750, 1500, 1200)
    with make_hand(emulator) as hand:
        assert hand.read_state().pulses == (0,) * 7
        hand.send_pulses(target)
        hand.flush()
        assert emulator.targets() == target.as_tuple()
        state = wait_for(lambda: (s := hand.read_state()).pulses == target.as_tuple() and s)
        assert not any(state.moving) and not state.any_alarm
        assert state.pulse("thumb_roll") == 1200


def test_moving_flag_while_travelling():
    with DHandEmulator(pulse_rate=3000.0) as emu, make_hand(emu) as hand:
        hand.send_pulses(PulseCommand(3000, 0, 0, 0, 0, 0, 0))
        hand.flush()
        state = hand.read_state()
        assert state.moving[0] and 0 <= state.pulses[0] < 3000
        assert not any(state.moving[1:])


def test_write_rate_limit_latest_command_wins(emulator):
    with make_hand(emulator, max_rate_hz=10.0) as hand:
        hand.send_pulses(PulseCommand(10, 0, 0, 0, 0, 0, 0))
        hand.flush()
        t0 = time.monotonic()
        for i in range(30):
            hand.send_pulses(PulseCommand(100 + i, 0, 0, 0, 0, 0, 0))
        hand.flush()
        elapsed = time.monotonic() - t0
        stats = hand.stats
        assert stats.writes <= 3  # first + at most one per 100 ms period
        assert stats.superseded >= 27
        assert emulator.targets()[0] == 129  # never a stale command last
        assert elapsed >= 0.09  # the second write waited for the rate period


def test_disconnect_holds_position(emulator):
    hand = make_hand(emulator, max_rate_hz=5.0)
    hand.connect()
    hand.send_pulses(PulseCommand(0, 2000, 0, 0, 0, 0, 0))
    hand.flush()
    hand.send_pulses(PulseCommand(0, 2500, 0, 0, 0, 0, 0))  # still rate-limited: dropped
    hand.disconnect()
    time.sleep(0.05)
    assert emulator.targets()[1] == 2000
    assert all(emulator.servo_on())  # servos stay on: fingers hold their pose
    assert not hand.is_connected
    with pytest.raises(DriverError, match="not connected"):
        hand.read_state()
    hand.disconnect()  # twice is fine


def test_unplug_raises_and_latches_fault(emulator):
    hand = make_hand(emulator)
    hand.connect()
    emulator.unplug()
    with pytest.raises(BusUnpluggedError, match="link lost"):
        hand.read_state()
    assert hand.faulted
    with pytest.raises(HandFaultError, match="reset_fault"):
        hand.send_pulses(PulseCommand.home())
    with pytest.raises(HandFaultError):
        hand.read_state()
    with pytest.raises(DriverError, match="does not exist"):
        hand.reset_fault()
    assert hand.faulted
    hand.disconnect()


def test_unplug_during_writes_latches_fault(emulator):
    hand = make_hand(emulator)
    hand.connect()
    emulator.unplug()
    hand.send_pulses(PulseCommand(5, 0, 0, 0, 0, 0, 0))
    with pytest.raises(DriverError):
        hand.flush()
    assert hand.faulted
    hand.disconnect()


def test_fault_drops_the_pending_command_and_flush_returns(emulator):
    hand = make_hand(emulator, max_rate_hz=2.0)
    hand.connect()
    hand.send_pulses(PulseCommand(1, 0, 0, 0, 0, 0, 0))
    hand.flush()
    hand.send_pulses(PulseCommand(2, 0, 0, 0, 0, 0, 0))  # waits ~0.5 s for its slot
    emulator.unplug()
    with pytest.raises(BusUnpluggedError):
        hand.read_state()
    t0 = time.monotonic()
    with pytest.raises(HandFaultError):
        hand.flush(timeout=1.0)
    assert time.monotonic() - t0 < 0.2
    hand.disconnect()


def test_timeout_when_emulator_is_silent(emulator):
    with make_hand(emulator, timeout_s=0.04, retries=1, max_consecutive_timeouts=5) as hand:
        emulator.silent = True
        t0 = time.monotonic()
        with pytest.raises(
            BusTimeoutError, match=r"slave 1 did not answer .* 0\.040 s x 2 attempts"
        ):
            hand.read_state()
        assert 0.07 <= time.monotonic() - t0 < 0.5
        assert not hand.faulted and hand.stats.timeouts == 1
        emulator.silent = False
        assert hand.read_state().pulses == (0,) * 7


def test_repeated_timeouts_latch_then_reset_fault(emulator):
    with make_hand(emulator, timeout_s=0.02, retries=0, max_consecutive_timeouts=2) as hand:
        emulator.silent = True
        for _ in range(2):
            with pytest.raises(BusTimeoutError):
                hand.read_state()
        with pytest.raises(HandFaultError, match="did not answer"):
            hand.read_state()
        emulator.silent = False
        hand.reset_fault()
        assert not hand.faulted
        hand.send_pulses(PulseCommand(7, 0, 0, 0, 0, 0, 0))
        hand.flush()
        assert emulator.targets()[0] == 7


def test_garbage_between_frames_is_tolerated(emulator):
    with make_hand(emulator) as hand:
        emulator.inject_garbage(40)
        time.sleep(0.01)
        assert hand.read_state().pulses == (0,) * 7
        emulator.inject_garbage(3)
        hand.send_pulses(PulseCommand(0, 0, 0, 0, 0, 0, 42))
        hand.flush()
        assert emulator.targets()[6] == 42


def test_garbled_reply_is_retried(emulator):
    with make_hand(emulator, timeout_s=0.03, retries=2) as hand:
        emulator.garble_next_replies(1)
        assert hand.read_state().pulses == (0,) * 7
        assert hand.stats.retries >= 1


def test_persistent_line_noise_times_out_cleanly(emulator):
    with make_hand(emulator, timeout_s=0.02, retries=1, max_consecutive_timeouts=10) as hand:
        emulator.garble_next_replies(1000)
        with pytest.raises(BusTimeoutError):
            hand.read_state()


def test_a_lost_reply_is_retried_by_the_driver_while_the_deadline_allows(emulator):
    """The hand applies the write but its answer is lost: the driver sends it again (pymodbus
    itself makes one attempt per request) and the command counts as written, not expired."""
    with make_hand(emulator, timeout_s=0.05, retries=2) as hand:
        writes = emulator.stats.target_writes
        emulator.drop_next_replies(1)
        cmd = PulseCommand.from_sequence([321] + [0] * 6, deadline=time.monotonic() + 1.0)
        hand.send_pulses(cmd)
        hand.flush(timeout=1.0)
        assert emulator.stats.target_writes - writes == 2  # the lost one and its retry
        assert emulator.stats.dropped_replies == 1 and emulator.targets()[0] == 321
        stats = hand.stats
        assert (stats.writes, stats.expired, stats.timeouts, stats.retries) == (1, 0, 0, 1)


def test_no_retry_reaches_the_hand_after_the_deadline(emulator):
    """Every answer lost, 3 attempts of 50 ms, a deadline 90 ms away: the first attempt and one
    retry go out before the deadline, the third is not sent (it was sent ~100 ms in before the
    driver ran the retries); the command counts as expired and the timeout is reported."""
    with make_hand(emulator, timeout_s=0.05, retries=2, max_consecutive_timeouts=5) as hand:
        writes = emulator.stats.target_writes
        emulator.drop_next_replies(1000)
        t0 = time.monotonic()
        deadline = t0 + 0.09
        hand.send_pulses(PulseCommand.from_sequence([654] + [0] * 6, deadline=deadline))
        with pytest.raises(BusExpiredError, match="in 2 attempt.*no retry sent"):
            hand.flush(timeout=1.0)
        time.sleep(max(0.0, t0 + 0.25 - time.monotonic()))  # past where a third attempt went
        stamps = list(emulator.target_write_times)[-(emulator.stats.target_writes - writes) :]
        assert len(stamps) == 2 and all(t0 <= t <= deadline for t in stamps)
        # the lost-answer attempts were applied: they reached the hand before the deadline
        assert emulator.targets()[0] == 654
        stats = hand.stats
        assert (stats.writes, stats.expired, stats.timeouts, stats.retries) == (0, 1, 1, 1)
        assert not hand.faulted
        emulator.drop_next_replies(0)
        hand.send_pulses(PulseCommand.from_sequence([655] + [0] * 6, deadline=t0 + 5.0))
        hand.flush(timeout=1.0)
        assert emulator.targets()[0] == 655 and hand.stats.writes == 1


def test_without_a_deadline_every_retry_is_made(emulator):
    with make_hand(emulator, timeout_s=0.03, retries=2, max_consecutive_timeouts=5) as hand:
        writes = emulator.stats.target_writes
        emulator.drop_next_replies(1000)
        hand.send_pulses(PulseCommand(77, 0, 0, 0, 0, 0, 0))
        with pytest.raises(BusTimeoutError, match="0\\.030 s x 3 attempts") as err:
            hand.flush(timeout=1.0)
        assert not isinstance(err.value, BusExpiredError)
        assert emulator.stats.target_writes - writes == 3 and hand.stats.expired == 0


def test_a_write_that_cannot_complete_before_its_deadline_is_not_started(emulator):
    """FC 16 of the seven targets and its answer take ~3.9 ms at 115200 baud: a write with
    less time left is not sent at all (TargetExpiredError, not a timeout)."""
    bus = ModbusBus(emulator.port, rmap.load().port)
    bus.open()
    try:
        requests = emulator.stats.requests
        with pytest.raises(TargetExpiredError, match="not sent"):
            bus.write_registers(1, 0x9900, [0] * 14, deadline=time.monotonic() + 0.001)
        with pytest.raises(TargetExpiredError, match="not sent"):
            bus.write_registers(1, 0x9900, [0] * 14, deadline=time.monotonic() - 0.001)
        time.sleep(0.02)
        assert emulator.stats.requests == requests
        bus.write_registers(1, 0x9900, [0, 5] + [0] * 12, deadline=time.monotonic() + 0.5)
        assert emulator.targets()[0] == 5
    finally:
        bus.close()


def test_a_reply_with_too_few_registers_is_a_driver_error(emulator):
    """A well-formed reply that does not answer the read (half the registers) is refused as a
    protocol error (a DriverError the control loop handles), and the next read works."""
    with make_hand(emulator) as hand:
        emulator.answer_next_reads_short(1)
        short = r"answered .read (\d+) registers at 0x[0-9a-f]+. with \d+ registers"
        with pytest.raises(BusProtocolError, match=short):
            hand.read_state()
        assert hand.read_state().pulses == (0,) * 7
        assert not hand.faulted


def test_modbus_exception_is_reported(tmp_path, emulator):
    raw = _raw_map()
    raw["actuators"]["thumb_flex"]["pulse_range"] = [0, 5000]  # wider than the device accepts
    path = tmp_path / "wide.yaml"
    path.write_text(yaml.safe_dump(raw))
    with make_hand(emulator, map=str(path)) as hand:
        hand.send_pulses(PulseCommand(4000, 0, 0, 0, 0, 0, 0, ranges=hand.pulse_ranges))
        with pytest.raises(BusProtocolError, match="exception 3 \\(illegal data value\\)"):
            hand.flush()
        assert not hand.faulted


def test_driver_checks_map_ranges(tmp_path, emulator):
    raw = _raw_map()
    raw["actuators"]["thumb_flex"]["pulse_range"] = [0, 2000]
    path = tmp_path / "narrow.yaml"
    path.write_text(yaml.safe_dump(raw))
    with make_hand(emulator, map=str(path)) as hand:
        with pytest.raises(PulseCommandError, match="thumb_flex = 2500 .*0..2000"):
            hand.send_pulses(PulseCommand(2500, 0, 0, 0, 0, 0, 0))


def test_alarm_flag_and_reset(emulator):
    with make_hand(emulator) as hand:
        emulator.raise_alarm("index_flex")
        assert hand.read_state().alarm == (False, True) + (False,) * 5
        hand.reset_alarms()
        assert not hand.read_state().any_alarm


def test_connect_failures_have_clear_messages(emulator):
    with pytest.raises(DriverError, match="does not exist"):
        ModbusHand(ModbusHandConfig(port="/dev/pts/does-not-exist")).connect()
    emulator.silent = True
    hand = make_hand(emulator, timeout_s=0.02, retries=0)
    with pytest.raises(DriverError, match="is not answering"):
        hand.connect()
    assert not hand.is_connected


def test_registry_builds_modbus_hand(emulator):
    hand = build_driver("hand", {"type": "modbus", "port": emulator.port, "max_rate_hz": 100})
    assert isinstance(hand, ModbusHand)
    with pytest.raises(DriverConfigError, match="unknown modbus hand keys"):
        build_driver("hand", {"type": "modbus", "port": emulator.port, "speed": 3})
    with pytest.raises(DriverConfigError, match="needs 'port'"):
        build_driver("hand", {"type": "modbus"})
    with pytest.raises(DriverConfigError, match="max_rate_hz"):
        build_driver("hand", {"type": "modbus", "port": "x", "max_rate_hz": 0})


def _as_from_a_shell() -> None:
    """Ctrl-C at its default in the child, as a shell starts it: a disposition of SIG_IGN (or a
    blocked SIGINT) left in the test process by a library would otherwise be inherited."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def test_emulator_main_logs_port_and_stops_on_ctrl_c():
    proc = subprocess.Popen(
        [sys.executable, "-m", "drivers.hand.modbus_emulator", "--pulse-rate", "60000"],
        cwd=REPO,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONPATH": str(REPO)},
        preexec_fn=_as_from_a_shell,
    )
    try:
        port = ""
        while not port:
            line = proc.stderr.readline()
            assert line, "emulator exited before logging its port"
            if "port=" in line:
                port = line.split("port=")[1].split()[0]
        with ModbusHand(ModbusHandConfig(port=port, timeout_s=0.2)) as hand:
            hand.send_pulses(PulseCommand(0, 0, 300, 0, 0, 0, 0))
            hand.flush()
            assert wait_for(lambda: hand.read_state().pulses[2] == 300)
    finally:
        proc.send_signal(signal.SIGINT)
        # Read the rest of its log while it stops (a full, unread pipe would block its logging);
        # the bound is for a loaded machine, the check is that Ctrl-C ends it cleanly.
        rest = proc.communicate(timeout=20)[1]
    assert proc.returncode == 0, rest
    assert "emulator stopped" in rest
