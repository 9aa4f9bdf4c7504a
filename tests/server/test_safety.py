"""Safety layer: limits, rate limits, watchdog, deadman, latching e-stop and driver fault."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import event, given, settings
from hypothesis import strategies as st

from server.safety.limits import EventKind, SafetyConfigError, SafetyLimits
from server.safety.step import Command, Hold, SafetyInputs, SafetyState, input_fresh, step
from sim.arm_limits import SDA5F_LIMITS
from sim.hand_spec import ACTUATORS

LIMITS = SafetyLimits()
HOME_ARM = (0.0,) * 7
HOME_HAND = (0,) * 7
DT = 1.0 / 60.0

special = st.sampled_from([math.nan, math.inf, -math.inf, 1e308, -1e308])
finite = st.one_of(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0), st.floats(-1e6, 1e6))


@st.composite
def vectors(draw: st.DrawFn) -> list[float] | None:
    """Mostly 7 finite values (incl. huge jumps); sometimes one NaN/inf, a wrong length or None."""
    kind = draw(st.sampled_from(["ok"] * 6 + ["corrupt", "corrupt", "length", "none"]))
    if kind == "none":
        return None
    if kind == "length":
        return draw(st.lists(finite, max_size=9).filter(lambda v: len(v) != 7))
    values = draw(st.lists(finite, min_size=7, max_size=7))
    if kind == "corrupt":
        values[draw(st.integers(0, 6))] = draw(st.one_of(special, st.floats()))
    return values


maybe_vec = vectors()


def _inputs(now: float, **kw: object) -> SafetyInputs:
    base = dict(input_stamp=now, deadman=True, arm_measured=HOME_ARM, hand_measured=HOME_HAND)
    base.update(kw)
    return SafetyInputs(**base)  # type: ignore[arg-type]


def _assert_safe(
    cmd: Command | Hold, prev: SafetyState, dt: float, now: float | None = None, resume=None
) -> None:
    if isinstance(cmd, Hold):
        return
    bounds = LIMITS.joint_bounds()
    if cmd.arm is not None:
        starting = prev.last_time is None or prev.last_arm_velocity is None
        ref = (resume or HOME_ARM) if starting else prev.last_arm or HOME_ARM
        arm_dt = LIMITS.nominal_dt if starting else dt
        if not starting and now is not None and prev.last_arm_time is not None:
            arm_dt = min(now - prev.last_arm_time, LIMITS.max_dt)
        for j, (q, (lo, hi)) in enumerate(zip(cmd.arm, bounds, strict=True)):
            assert math.isfinite(q) and lo <= q <= hi
            assert abs(q - ref[j]) <= LIMITS.max_joint_step + 1e-12
            vmax = LIMITS.velocity_scale * SDA5F_LIMITS.velocity[j]
            assert abs(q - ref[j]) <= vmax * arm_dt + 1e-9
    if cmd.hand is not None:
        ref_hand = HOME_HAND if prev.last_time is None else prev.last_hand or HOME_HAND
        for p, r, (lo, hi) in zip(cmd.hand, ref_hand, LIMITS.pulse_bounds(), strict=True):
            assert isinstance(p, int) and lo <= p <= hi
            assert abs(p - r) <= LIMITS.max_pulse_rate * dt + 1e-9


cycle = st.tuples(
    maybe_vec,  # arm target
    maybe_vec,  # hand target
    st.one_of(
        st.floats(0.0, 0.09), st.floats(0.0, 0.09), st.floats(0.0, 0.3), special, st.just(-1.0)
    ),  # input age
    st.one_of(st.floats(0.0, 0.05), st.floats(0.0, 0.2)),  # cycle length
    st.sampled_from([True] * 5 + [False]),  # deadman
    st.sampled_from([False] * 9 + [True]),  # estop
    st.booleans(),  # rearm
    st.sampled_from([True] * 3 + [False]),  # arm_step
    st.sampled_from([None, None, (0.05,) * 7]),  # arm_resume_from
)


@settings(max_examples=100, deadline=None, derandomize=True)
@given(st.lists(cycle, min_size=1, max_size=25))
def test_never_emits_out_of_limit_or_non_finite_commands(cycles: list) -> None:
    state, now, commands = SafetyState(), 100.0, 0
    for arm, hand, age, dt, deadman, estop, rearm, arm_step, resume in cycles:
        now += dt
        inputs = _inputs(
            now,
            arm_target=arm,
            hand_target=hand,
            input_stamp=now - age,
            deadman=deadman,
            estop=estop,
            rearm=rearm,
            arm_step=arm_step,
            arm_resume_from=resume,
        )
        cmd, new_state, events = step(state, inputs, now)
        effective_dt = LIMITS.nominal_dt if state.last_time is None else min(dt, LIMITS.max_dt)
        _assert_safe(cmd, state, effective_dt, now, resume)
        if isinstance(cmd, Command) and cmd.arm is not None:
            assert arm_step and new_state.motion_time > 0.0
            if new_state.motion_epoch == state.motion_epoch:
                assert new_state.motion_time > state.motion_time  # the limiter's clock runs on
        if isinstance(cmd, Hold):
            assert events and cmd.reason in {e.kind for e in events}
        if not input_fresh(now - age, now) and not isinstance(cmd, Hold):
            pytest.fail("a stale input produced a command")
        assert sum(c for _, c in new_state.counts) == sum(c for _, c in state.counts) + len(events)
        state = new_state
        commands += isinstance(cmd, Command) and (cmd.arm is not None or cmd.hand is not None)
    event(f"commands emitted: {min(commands, 5)}")


def test_seeded_random_walk_with_glitches_stays_safe() -> None:
    rng = np.random.default_rng(7)
    state, now, commands = SafetyState(), 10.0, 0
    for _ in range(600):
        dt = float(rng.choice([DT, DT, DT, 0.0, 0.3]))
        now += dt
        arm = rng.uniform(-5.0, 5.0, 7)
        hand = rng.uniform(-500.0, 3500.0, 7)
        if rng.random() < 0.05:
            arm[rng.integers(7)] = rng.choice([np.nan, np.inf, -np.inf])
        stamp = now - float(rng.choice([0.0, 0.01, 0.5]))
        inputs = _inputs(now, arm_target=tuple(arm), hand_target=tuple(hand), input_stamp=stamp)
        cmd, new_state, _ = step(state, inputs, now)
        effective_dt = LIMITS.nominal_dt if state.last_time is None else min(dt, LIMITS.max_dt)
        _assert_safe(cmd, state, effective_dt)
        commands += isinstance(cmd, Command)
        state = new_state
    assert commands > 300


def test_huge_jump_is_clamped_and_rate_limited() -> None:
    target = (100.0, -100.0, 3.0, 2.5, 0.1, 0.0, 0.0)
    cmd, state, events = step(SafetyState(), _inputs(1.0, arm_target=target), 1.0)
    assert isinstance(cmd, Command)
    kinds = {e.kind for e in events}
    assert EventKind.JOINT_LIMIT in kinds
    assert kinds & {EventKind.STEP_LIMIT, EventKind.VELOCITY_LIMIT, EventKind.ACCELERATION_LIMIT}
    assert max(abs(q) for q in cmd.arm) <= LIMITS.max_joint_step
    assert state.count(EventKind.JOINT_LIMIT) >= 2
    # Converges to the clamped target over many fresh cycles, never past the bounds.
    now = 1.0
    for _ in range(2000):
        now += DT
        cmd, state, _ = step(state, _inputs(now, arm_target=target), now)
    lo, hi = LIMITS.joint_bounds()[0]
    assert cmd.arm[0] == pytest.approx(hi)
    assert cmd.arm[1] == pytest.approx(LIMITS.joint_bounds()[1][0])
    assert cmd.arm[4] == pytest.approx(0.1)


def test_hand_pulses_clamped_rounded_and_rate_limited() -> None:
    target = (5000.0, -20.0, 1500.4, 100.0, 0.0, 2000.0, 700.0)
    cmd, _, events = step(SafetyState(), _inputs(1.0, hand_target=target), 1.0)
    assert isinstance(cmd, Command) and cmd.arm is None
    max_step = math.floor(LIMITS.max_pulse_rate * LIMITS.nominal_dt)
    assert cmd.hand == (max_step, 0, max_step, 100, 0, max_step, max_step)
    assert {e.joint for e in events if e.kind is EventKind.PULSE_LIMIT} == {
        "thumb_flex",
        "index_flex",
        "thumb_yaw",
    }
    assert all(a.pulse_min <= p <= a.pulse_max for p, a in zip(cmd.hand, ACTUATORS, strict=True))


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_targets_hold(bad: float) -> None:
    cmd, state, events = step(SafetyState(), _inputs(1.0, arm_target=(bad,) + (0.0,) * 6), 1.0)
    assert cmd == Hold(EventKind.NON_FINITE)
    assert state.count(EventKind.NON_FINITE) == 1
    cmd, _, _ = step(SafetyState(), _inputs(1.0, hand_target=(0,) * 6 + (bad,)), 1.0)
    assert cmd == Hold(EventKind.NON_FINITE)
    cmd, _, _ = step(SafetyState(), _inputs(1.0, arm_target=HOME_ARM), bad)
    assert cmd == Hold(EventKind.CLOCK)
    cmd, _, _ = step(SafetyState(), _inputs(1.0, arm_target=(0.0,) * 6), 1.0)
    assert cmd == Hold(EventKind.BAD_INPUT)


def test_watchdog_holds_stale_input_and_never_replays() -> None:
    assert input_fresh(1.0, 1.05) and not input_fresh(1.0, 1.2)
    assert not input_fresh(1.1, 1.0)  # from the future
    assert not input_fresh(math.nan, 1.0) and not input_fresh(1.0, math.inf)
    target = (0.01,) * 7
    cmd, state, _ = step(SafetyState(), _inputs(1.0, arm_target=target), 1.0)
    assert isinstance(cmd, Command)
    cmd, state, events = step(state, _inputs(1.0, arm_target=target), 1.2)  # same stamp, late
    assert cmd == Hold(EventKind.STALE_INPUT) and events[0].kind is EventKind.STALE_INPUT
    assert state.last_time is None  # limiters restart from rest
    cmd, state, _ = step(state, _inputs(1.21, arm_target=target, input_stamp=0.9), 1.21)
    assert cmd == Hold(EventKind.STALE_INPUT)


def test_deadman_gates_motion() -> None:
    cmd, state, _ = step(SafetyState(), _inputs(1.0, arm_target=HOME_ARM, deadman=False), 1.0)
    assert cmd == Hold(EventKind.DEADMAN)
    cmd, state, _ = step(state, _inputs(1.01, arm_target=HOME_ARM), 1.01)
    assert isinstance(cmd, Command)
    cmd, state, _ = step(state, _inputs(1.02, arm_target=HOME_ARM, deadman=False), 1.02)
    assert cmd == Hold(EventKind.DEADMAN)
    assert state.count(EventKind.DEADMAN) == 2


def test_estop_latches_until_rearmed() -> None:
    state = SafetyState()
    cmd, state, _ = step(state, _inputs(1.0, arm_target=HOME_ARM, estop=True), 1.0)
    assert cmd == Hold(EventKind.ESTOP) and state.estop_latched
    cmd, state, _ = step(state, _inputs(1.1, arm_target=HOME_ARM), 1.1)  # released, still held
    assert cmd == Hold(EventKind.ESTOP)
    cmd, state, _ = step(state, _inputs(1.2, rearm=True), 1.2)  # deadman held: refused
    assert state.estop_latched
    cmd, state, _ = step(state, _inputs(1.3, rearm=True, estop=True, deadman=False), 1.3)
    assert state.estop_latched  # still pressed: refused
    cmd, state, events = step(state, _inputs(1.4, rearm=True, deadman=False), 1.4)
    assert not state.estop_latched and EventKind.REARMED in {e.kind for e in events}
    assert cmd == Hold(EventKind.DEADMAN)
    cmd, state, _ = step(state, _inputs(1.5, arm_target=HOME_ARM), 1.5)
    assert isinstance(cmd, Command)


def test_driver_fault_latches_until_cleared() -> None:
    state = SafetyState()
    cmd, state, _ = step(
        state, _inputs(1.0, arm_target=HOME_ARM, driver_fault="hand: timeout"), 1.0
    )
    assert cmd == Hold(EventKind.FAULT) and state.fault == "hand: timeout"
    cmd, state, _ = step(state, _inputs(1.1, arm_target=HOME_ARM), 1.1)
    assert cmd == Hold(EventKind.FAULT)
    _, state, _ = step(state, _inputs(1.2, clear_fault=True), 1.2)  # deadman held: refused
    assert state.fault is not None
    _, state, events = step(state, _inputs(1.3, clear_fault=True, deadman=False), 1.3)
    assert state.fault is None and EventKind.FAULT_CLEARED in {e.kind for e in events}
    cmd, state, _ = step(state, _inputs(1.4, arm_target=HOME_ARM), 1.4)
    assert isinstance(cmd, Command)


def test_no_reference_and_measured_outside_limits_hold() -> None:
    inputs = SafetyInputs(arm_target=HOME_ARM, input_stamp=1.0, deadman=True)
    assert step(SafetyState(), inputs, 1.0)[0] == Hold(EventKind.NO_REFERENCE)
    outside = (10.0,) + (0.0,) * 6
    cmd, _, _ = step(SafetyState(), _inputs(1.0, arm_target=HOME_ARM, arm_measured=outside), 1.0)
    assert cmd == Hold(EventKind.JOINT_LIMIT)


def test_clock_going_back_holds() -> None:
    _, state, _ = step(SafetyState(), _inputs(2.0, arm_target=HOME_ARM), 2.0)
    cmd, _, _ = step(state, _inputs(1.9, arm_target=HOME_ARM), 1.9)
    assert cmd == Hold(EventKind.CLOCK)


far_targets = st.lists(st.floats(-1.5, 1.5), min_size=7, max_size=7)


@settings(max_examples=150, deadline=None, derandomize=True)
@given(
    far_targets,
    st.lists(st.floats(0.005, 0.05), min_size=5, max_size=60),
    st.sampled_from([None, (0.05,) * 7]),
)
def test_a_far_first_target_is_approached_at_the_approach_velocity(
    target: list[float], dts: list[float], resume_from
) -> None:
    start = resume_from or HOME_ARM
    far = max(abs(a - b) for a, b in zip(target, start, strict=True))
    state, now = SafetyState(), 10.0
    positions = [start]
    for dt in dts:
        now += dt
        inputs = _inputs(now, arm_target=target, arm_resume_from=resume_from)
        cmd, state, events = step(state, inputs, now)
        assert isinstance(cmd, Command) and cmd.arm is not None
        positions.append(cmd.arm)
        if far > LIMITS.continuity_distance and len(positions) == 2:
            assert EventKind.CONTINUITY in {e.kind for e in events}
    for i, (a, b) in enumerate(zip(positions, positions[1:], strict=False)):
        spent = LIMITS.nominal_dt if i == 0 else min(dts[i], LIMITS.max_dt)
        moved = max(abs(x - y) for x, y in zip(a, b, strict=True))
        near = max(abs(min(max(t, lo), hi) - q) for t, q, (lo, hi) in
                   zip(target, a, LIMITS.joint_bounds(), strict=True))  # fmt: skip
        if far > LIMITS.continuity_distance and near > LIMITS.continuity_distance:
            assert moved <= LIMITS.approach_velocity * spent + 1e-12  # still approaching
    assert state.motion_epoch == 1 and state.motion_origin == start
    expected = LIMITS.nominal_dt + sum(min(dt, LIMITS.max_dt) for dt in dts[1:])
    assert state.motion_time == pytest.approx(expected)


def test_the_arm_steps_only_on_arm_cycles_and_restarts_from_rest_after_a_gap() -> None:
    target = (0.3,) + (0.0,) * 6
    cmd, state, _ = step(SafetyState(), _inputs(1.0, arm_target=target), 1.0)
    first = cmd.arm
    cmd, state, _ = step(state, _inputs(1.01, arm_target=target, arm_step=False), 1.01)
    assert cmd.arm is None and state.last_arm == first and state.last_arm_velocity is not None
    cmd, state, _ = step(state, _inputs(1.04, arm_target=target), 1.04)
    assert state.motion_time == pytest.approx(LIMITS.nominal_dt + 0.04)  # since its last step
    _, state, _ = step(state, _inputs(1.05, arm_target=None), 1.05)  # clutch released
    assert state.last_arm_velocity is None
    resume_at = (0.2,) + (0.0,) * 6  # where the arm rests (its last point)
    _, state, _ = step(state, _inputs(1.06, arm_target=target, arm_resume_from=resume_at), 1.06)
    assert state.motion_epoch == 2 and state.motion_origin == resume_at


def test_limits_config_is_validated() -> None:
    with pytest.raises(SafetyConfigError, match="max_input_age"):
        SafetyLimits(max_input_age=math.nan)
    with pytest.raises(SafetyConfigError, match="joint_margin"):
        SafetyLimits(joint_margin=-1.0)
    with pytest.raises(SafetyConfigError, match="pulse_margin"):
        SafetyLimits(pulse_margin=-1)
    with pytest.raises(SafetyConfigError, match="too narrow"):
        SafetyLimits(pulse_margin=800)
    with pytest.raises(SafetyConfigError, match="pulse_limits"):
        SafetyLimits(pulse_limits=((0, 10),))
    with pytest.raises(SafetyConfigError, match="approach_velocity"):
        SafetyLimits(approach_velocity=0.0)
