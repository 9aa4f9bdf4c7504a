"""SimHand: pulse -> joint coupling, rate-limited actuators, state rate, refusals, hold."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from drivers.errors import DriverConfigError, DriverError
from drivers.hand import HandState, PulseCommand, PulseCommandError, PulseRanges
from drivers.hand.sim_hand import (
    SIM_PULSE_RANGES,
    SimHand,
    SimHandConfig,
    joint_angles_from_pulses,
    pulses_from_joint_angles,
    ramp,
)
from drivers.registry import build_driver, registered_types
from sim.finger_coupling import free_flexion
from sim.hand_spec import ACTUATORS, ALL_JOINT_NAMES, FINGER_BY_NAME

GRASP = (1500, 2000, 2000, 2000, 2000, 750, 1000)
FULL_STROKE_S = 0.5  # flexions at 6000 pulses/s, thumb yaw and roll at 3000 pulses/s


@pytest.fixture
def hand() -> Iterator[SimHand]:
    with SimHand(SimHandConfig(full_stroke_s=FULL_STROKE_S)) as driver:
        assert isinstance(driver, SimHand)
        yield driver


def collect(hand: SimHand, duration: float) -> list[HandState]:
    """Every state the hand publishes during `duration` s."""
    states = [hand.read_state()]
    end = time.monotonic() + duration
    while time.monotonic() < end:
        states.append(hand.wait_for_state(states[-1].stamp, timeout=0.5))
    return states


# -- coupling ------------------------------------------------------------------------------


def test_pulses_map_through_the_finger_coupling() -> None:
    angles = dict(zip(ALL_JOINT_NAMES, joint_angles_from_pulses(GRASP), strict=True))
    index = FINGER_BY_NAME["index"]
    expected = free_flexion(2000 / 3000, index.flex_limits)
    assert [angles[j] for j in index.flex_joint_names] == pytest.approx(expected)
    assert angles["thumb_yaw"] == pytest.approx(math.radians(50.0) / 2)
    closed = joint_angles_from_pulses([a.pulse_max for a in ACTUATORS])
    assert closed[ALL_JOINT_NAMES.index("pinky_flex3")] == pytest.approx(math.radians(80.0))


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.tuples(*(st.integers(a.pulse_min, a.pulse_max) for a in ACTUATORS)))
def test_pulses_round_trip_through_joint_angles(pulses: tuple[int, ...]) -> None:
    assert pulses_from_joint_angles(joint_angles_from_pulses(pulses)) == pulses


@settings(max_examples=200, deadline=None, derandomize=True)
@given(
    start=st.floats(0, 3000),
    target=st.floats(0, 3000),
    rate=st.floats(1, 1e4),
    elapsed=st.floats(-1, 10),
)
def test_ramp_is_rate_limited_and_stops_at_the_target(
    start: float, target: float, rate: float, elapsed: float
) -> None:
    p = ramp(start, target, rate, elapsed)
    assert min(start, target) <= p <= max(start, target)
    assert abs(p - start) <= rate * max(elapsed, 0.0) + 1e-9
    assert ramp(start, target, rate, abs(target - start) / rate + 1e-6) == target


# -- registry and lifecycle ----------------------------------------------------------------


def test_registry_builds_the_sim_hand() -> None:
    assert "sim" in registered_types("hand")
    hand = build_driver("hand", {"type": "sim", "full_stroke_s": 2.0, "initial_pulses": GRASP})
    assert isinstance(hand, SimHand)
    assert hand.config.pulse_rates == (1500.0,) * 5 + (750.0, 750.0)
    assert hand.pulse_ranges == SIM_PULSE_RANGES
    with pytest.raises(DriverConfigError, match="accepted"):
        build_driver("hand", {"type": "sim", "port": "/dev/ttyUSB0"})
    with pytest.raises(DriverConfigError, match="full_stroke_s"):
        build_driver("hand", {"type": "sim", "full_stroke_s": 0})
    with pytest.raises(DriverConfigError, match="thumb_yaw"):
        build_driver("hand", {"type": "sim", "initial_pulses": [0] * 5 + [1501, 0]})


def test_connect_disconnect_and_context_manager() -> None:
    hand = SimHand(SimHandConfig(initial_pulses=GRASP))
    assert not hand.is_connected
    with pytest.raises(DriverError, match="not connected"):
        hand.read_state()
    with pytest.raises(DriverError, match="not connected"):
        hand.send_pulses(PulseCommand.home())
    with hand as same:
        assert same is hand and hand.is_connected
        state = hand.read_state()
        assert state.pulses == GRASP and not state.any_alarm and not any(state.moving)
        assert hand.joint_angles()["middle_flex1"] == pytest.approx(math.radians(90) * 2 / 3)
    assert not hand.is_connected
    hand.disconnect()  # idempotent
    with pytest.raises(DriverError, match="not connected"):
        hand.read_state()


# -- motion --------------------------------------------------------------------------------


def test_pulses_reached_at_the_pulse_rate(hand: SimHand) -> None:
    rates = hand.config.pulse_rates
    t0 = time.monotonic()
    hand.send_pulses(PulseCommand(*GRASP))
    expected = max(p / r for p, r in zip(GRASP, rates, strict=True))  # 2000 / 6000 s
    states = collect(hand, expected + 0.1)
    final = states[-1]
    assert final.pulses == GRASP and not any(final.moving)
    assert any(all(s.moving[:5]) for s in states)
    arrival = next(s.stamp for s in states if not any(s.moving) and s.stamp > t0)
    assert expected - 1e-3 <= arrival - t0 <= expected + 0.1  # never early; late only by load
    for a, b in zip(states, states[1:], strict=False):
        for pa, pb, rate in zip(a.pulses, b.pulses, rates, strict=True):
            assert abs(pb - pa) <= rate * (b.stamp - a.stamp) + 1  # +1: integer rounding


def test_new_command_replaces_the_target(hand: SimHand) -> None:
    hand.send_pulses(PulseCommand(*GRASP))
    time.sleep(0.05)
    hand.send_pulses(PulseCommand.home())
    states = collect(hand, 0.2)
    assert max(s.pulse("index_flex") for s in states) < 2000
    assert states[-1].pulses == (0,) * 7


def test_state_rate_is_at_least_100_hz(hand: SimHand) -> None:
    states = collect(hand, 0.4)
    stamps = np.array([s.stamp for s in states])
    assert np.all(np.diff(stamps) > 0)
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    assert rate >= 100.0, f"{rate:.0f} Hz"


def test_invalid_commands_raise_and_do_not_move(hand: SimHand) -> None:
    with pytest.raises(PulseCommandError, match="integer"):
        PulseCommand.from_sequence([math.nan] + list(GRASP[1:]))
    wide = PulseRanges(((0, 5000),) * 7)
    with pytest.raises(PulseCommandError, match="index_flex = 3001 pulses is out of range"):
        hand.send_pulses(PulseCommand(0, 3001, 0, 0, 0, 0, 0, ranges=wide))
    with pytest.raises(PulseCommandError, match="thumb_roll = 1600"):
        hand.send_pulses(PulseCommand(0, 0, 0, 0, 0, 0, 1600, ranges=wide))
    with pytest.raises(PulseCommandError, match="expected a PulseCommand"):
        hand.send_pulses(GRASP)  # type: ignore[arg-type]
    assert issubclass(PulseCommandError, DriverError)
    states = collect(hand, 0.05)
    assert all(s.pulses == (0,) * 7 and not any(s.moving) for s in states)


def test_disconnect_holds_the_position() -> None:
    hand = SimHand(SimHandConfig(full_stroke_s=1.0))
    hand.connect()
    hand.send_pulses(PulseCommand(*GRASP))
    time.sleep(0.1)
    held = hand.read_state().pulses
    hand.disconnect()
    hand.connect()
    try:
        resumed = hand.wait_for_state(time.monotonic(), 0.5)
        assert not any(resumed.moving)
        assert all(
            h <= r < g for h, r, g in zip(held[:5], resumed.pulses[:5], GRASP[:5], strict=True)
        )
        later = hand.wait_for_state(time.monotonic() + 0.05, 0.5)
        assert later.pulses == resumed.pulses
    finally:
        hand.disconnect()
