"""Simulated D-Hand 5ST-like hand: rate-limited actuators driving the PyBullet hand model."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drivers.device import check_deadline
from drivers.errors import DriverConfigError, DriverError
from drivers.hand.hand import (
    ACTUATOR_NAMES,
    HandDriver,
    HandState,
    PulseCommand,
    PulseCommandError,
    PulseRanges,
)
from drivers.rate_loop import run_at_rate
from drivers.registry import register, reject_unknown_keys
from drivers.sim_device import SimModelThread
from sim.finger_coupling import free_flexion, stroke_of
from sim.hand_spec import (
    ACTUATORS,
    ALL_JOINT_NAMES,
    FINGER_BY_NAME,
    ActuatorSpec,
    joint_to_pulse,
    pulse_to_joint,
)
from sim.physics_scene import pybullet  # imported there with its C banner silenced

logger = logging.getLogger(__name__)

if tuple(a.name for a in ACTUATORS) != ACTUATOR_NAMES:
    raise ImportError("sim.hand_spec.ACTUATORS and drivers.hand.ACTUATOR_NAMES disagree")

SIM_PULSE_RANGES = PulseRanges(tuple((a.pulse_min, a.pulse_max) for a in ACTUATORS))
"""Pulse ranges of the simulated hand (those of sim/hand_spec.py, eq. 3 order)."""


def _stroke(actuator: ActuatorSpec, pulse: float) -> float:
    return (pulse - actuator.pulse_min) / (actuator.pulse_max - actuator.pulse_min)


def joint_angles_from_pulses(pulses: Sequence[float]) -> tuple[float, ...]:
    """Joint angles (rad) of the unobstructed hand, in sim.hand_spec.ALL_JOINT_NAMES order.

    A flexion actuator's stroke drives its finger's three joints through
    `sim.finger_coupling.free_flexion`; thumb yaw and roll map linearly (`pulse_to_joint`).
    """
    angles: dict[str, float] = {}
    for actuator, pulse in zip(ACTUATORS, pulses, strict=True):
        if actuator.joint is not None:
            angles[actuator.joint] = pulse_to_joint(actuator, pulse)
        else:
            finger = FINGER_BY_NAME[actuator.finger]
            q = free_flexion(_stroke(actuator, pulse), finger.flex_limits)
            angles.update(zip(finger.flex_joint_names, q, strict=True))
    return tuple(angles[name] for name in ALL_JOINT_NAMES)


def pulses_from_joint_angles(angles: Sequence[float]) -> tuple[int, ...]:
    """Nearest integer pulses (eq. 3 order) of joint angles (rad, ALL_JOINT_NAMES order).

    A finger's pulse is the one whose stroke gives the same flexion sum (`stroke_of`), so it is
    also right for a finger whose proximal joints were stopped by contact.
    """
    by_name = dict(zip(ALL_JOINT_NAMES, angles, strict=True))
    pulses = []
    for actuator in ACTUATORS:
        if actuator.joint is not None:
            pulses.append(joint_to_pulse(actuator, by_name[actuator.joint]))
            continue
        finger = FINGER_BY_NAME[actuator.finger]
        stroke = stroke_of([by_name[j] for j in finger.flex_joint_names], finger.flex_limits)
        pulse = actuator.pulse_min + stroke * (actuator.pulse_max - actuator.pulse_min)
        pulses.append(int(round(min(max(pulse, actuator.pulse_min), actuator.pulse_max))))
    return tuple(pulses)


def ramp(start: float, target: float, rate: float, elapsed: float) -> float:
    """Position (pulses) moving from `start` towards `target` at `rate` pulses/s after
    `elapsed` s; it stops exactly at `target`."""
    step = rate * max(elapsed, 0.0)
    if abs(target - start) <= step:
        return target
    return start + math.copysign(step, target - start)


@dataclass(frozen=True)
class SimHandConfig:
    """Settings of the simulated hand.

    `rate_hz`: state loop rate (100..1000 Hz). `full_stroke_s`: time (s) an actuator takes for
    its whole pulse range, so the flexions move at 3000 / `full_stroke_s` and thumb yaw and roll
    at 1500 / `full_stroke_s` pulses/s. `initial_pulses` (default: the open hand): the start
    position, 7 integers in eq. 3 order. `urdf`: hand model (default assets/hand/dhand5st.urdf).
    """

    rate_hz: float = 250.0
    full_stroke_s: float = 1.0
    initial_pulses: tuple[int, ...] | None = None
    urdf: str | None = None
    connect_timeout: float = 5.0

    def __post_init__(self) -> None:
        if not 100.0 <= self.rate_hz <= 1000.0:
            raise DriverConfigError(f"rate_hz {self.rate_hz!r} invalid (accepted: 100..1000 Hz)")
        for name in ("full_stroke_s", "connect_timeout"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise DriverConfigError(f"{name} {value!r} invalid (accepted: a number > 0)")
        if self.initial_pulses is not None:
            try:
                home = PulseCommand.from_sequence(self.initial_pulses, SIM_PULSE_RANGES)
            except DriverError as e:
                raise DriverConfigError(f"initial_pulses invalid: {e}") from e
            object.__setattr__(self, "initial_pulses", home.as_tuple())

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> SimHandConfig:
        """Validate a registry config mapping (without its `type` key)."""
        reject_unknown_keys(cls, config, "sim hand")
        return cls(**config)

    @property
    def urdf_path(self) -> Path:
        """The hand model to load."""
        if self.urdf is not None:
            return Path(self.urdf)
        from assets import asset_path

        return asset_path("hand", "dhand5st.urdf")

    @property
    def pulse_rates(self) -> tuple[float, ...]:
        """Speed of each actuator in pulses/s (eq. 3 order)."""
        return tuple((high - low) / self.full_stroke_s for low, high in SIM_PULSE_RANGES.limits)


@register("hand", "sim")
def build_sim_hand(config: Mapping[str, Any]) -> SimHand:
    """Registry factory: `{"type": "sim", ...}` (see SimHandConfig)."""
    return SimHand(SimHandConfig.from_mapping(config))


class SimHand(SimModelThread[HandState], HandDriver):
    """The hand model in a private PyBullet DIRECT client, stepped by its own thread.

    Each actuator moves from where it is towards its newest target at its pulse rate (a newer
    command replaces the target, as on the Modbus hand). The thread samples the actuators at
    `rate_hz`, maps them to the 17 joint angles (free flexion: no object, no contact), sets
    the model's joints kinematically and reads them back into the latest HandState (pulses
    recovered from the joint angles, `moving` while an actuator is short of its target,
    stamped with the sample's `time.monotonic()`). `send_pulses` never waits for the thread.

    Commands outside the sim hand's ranges raise PulseCommandError and change nothing; so do
    commands past their deadline or sent while halted (`halt()` stops every actuator where it
    is). `commands_accepted` counts the commands that changed the targets.
    `disconnect()` stops every actuator where it is (the hand holds that position, and keeps it
    across reconnects) and ends the thread. The real hand instead finishes its last written move.
    """

    def __init__(self, config: SimHandConfig | None = None) -> None:
        self.config = config or SimHandConfig()
        self._what = "sim hand"
        home = self.config.initial_pulses or PulseCommand.home(SIM_PULSE_RANGES).as_tuple()
        self._rates = self.config.pulse_rates
        self._cond = threading.Condition()
        self._start: tuple[float, ...] = tuple(float(p) for p in home)
        self._target: tuple[float, ...] = self._start
        self._t0 = 0.0
        self._state: HandState | None = None
        self._angles: tuple[float, ...] | None = None
        self._init_model_thread()
        self.commands_accepted = 0

    @property
    def pulse_ranges(self) -> PulseRanges:
        """Accepted pulse ranges (those of the simulated hand)."""
        return SIM_PULSE_RANGES

    def connect(self) -> None:
        if self.is_connected:
            return
        path = self.config.urdf_path
        self._start_model_thread(path, self.config.connect_timeout)
        logger.info(
            "sim hand connected (%s, %.0f Hz, full stroke in %.2f s)",
            path.name,
            self.config.rate_hz,
            self.config.full_stroke_s,
        )

    def disconnect(self) -> None:
        if self._thread is None:
            return
        with self._cond:
            held = self._position_at(time.monotonic())
            self._start, self._target = held, held
        try:  # let the thread publish the held position once more
            self.wait_for_state(time.monotonic(), timeout=0.5)
        except DriverError:
            pass  # the thread already stopped; the hold still applies at the next connect
        self._shutdown()
        logger.info("sim hand disconnected, holding %s pulses", [round(p) for p in held])

    def send_pulses(self, cmd: PulseCommand) -> None:
        if not isinstance(cmd, PulseCommand):
            raise PulseCommandError(
                f"expected a PulseCommand, got {type(cmd).__name__} "
                f"(build one with PulseCommand.from_sequence)"
            )
        SIM_PULSE_RANGES.check(cmd.as_tuple())
        if not self.is_connected:
            raise DriverError("sim hand is not connected: call connect() first")
        with self._cond:
            self._refuse_if_halted("pulse command")
            check_deadline(cmd.deadline, "pulse command")
            now = time.monotonic()
            self._start = self._position_at(now)
            self._target = tuple(float(p) for p in cmd.as_tuple())
            self._t0 = now
            self.commands_accepted += 1
        logger.debug("hand target %s pulses", cmd.as_tuple())

    def _halt_motion(self) -> None:
        """Every actuator stops where it is."""
        with self._cond:
            held = self._position_at(time.monotonic())
            self._start, self._target = held, held

    def read_state(self) -> HandState:
        if not self.is_connected:
            raise DriverError("sim hand is not connected: call connect() first")
        with self._cond:
            state = self._state
        assert state is not None  # set before connect() returns
        return state

    # -- simulation extras -----------------------------------------------------------------

    def joint_angles(self) -> dict[str, float]:
        """Joint angles (rad) of the model at the latest state, by URDF joint name."""
        with self._cond:
            angles = self._angles
        if angles is None:
            raise DriverError("sim hand has no state yet: call connect()")
        return dict(zip(ALL_JOINT_NAMES, angles, strict=True))

    # -- internals -------------------------------------------------------------------------

    def _position_at(self, t: float) -> tuple[float, ...]:
        """Actuator positions (pulses, float) at `t` (call with the lock held)."""
        elapsed = t - self._t0
        return tuple(
            ramp(s, g, r, elapsed)
            for s, g, r in zip(self._start, self._target, self._rates, strict=True)
        )

    def _serve(self, client: int, body: int) -> None:
        names = {}
        for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
            names[pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode()] = j
        missing = [n for n in ALL_JOINT_NAMES if n not in names]
        if missing:
            raise DriverError(f"hand model {self.config.urdf_path} lacks the joints {missing}")
        self._loop(client, body, [names[n] for n in ALL_JOINT_NAMES])

    def _loop(self, client: int, body: int, joints: list[int]) -> None:
        def step(now: float) -> None:
            with self._cond:
                pulses = self._position_at(now)
                target = self._target
            for j, q in zip(joints, joint_angles_from_pulses(pulses), strict=True):
                pybullet.resetJointState(body, j, q, physicsClientId=client)
            readback = pybullet.getJointStates(body, joints, physicsClientId=client)
            angles = tuple(s[0] for s in readback)
            state = HandState(
                pulses=pulses_from_joint_angles(angles),
                alarm=(False,) * len(ACTUATOR_NAMES),
                moving=tuple(p != g for p, g in zip(pulses, target, strict=True)),
                stamp=now,
            )
            with self._cond:
                self._state, self._angles = state, angles
                self._cond.notify_all()
            self._ready.set()

        run_at_rate(self._stop, self.config.rate_hz, step, "sim hand")
