"""The per-cycle limiters of the safety layer: pure functions of values (server/safety/step.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import replace as _replace
from typing import Any

from server.safety.limits import EventKind, SafetyEvent, SafetyLimits
from sim.hand_spec import ACTUATORS


def limit_arm(
    limits: SafetyLimits,
    target: tuple[float, ...],
    ref: tuple[float, ...],
    v_prev: tuple[float, ...],
    dt: float,
    events: list[SafetyEvent],
    speed_cap: float | None = None,
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Joint command (rad) and velocity (rad/s) one cycle of `dt` s from `ref` towards `target`.

    Position limits (with the margin) first, then the step, velocity (scaled rated speed, or
    `speed_cap` rad/s if lower) and acceleration limits with a braking cap so the joint can
    stop at its goal; position limits win over the acceleration limit.
    """
    out, velocity = [], []
    bounds = limits.joint_bounds()
    for j, name in enumerate(limits.arm.names):
        lo, hi = bounds[j]
        goal = min(max(target[j], lo), hi)
        if goal != target[j]:
            events.append(
                SafetyEvent(EventKind.JOINT_LIMIT, f"{name} target {target[j]:.4f} rad clamped "
                            f"to {goal:.4f} (accepted {lo:.4f}..{hi:.4f})", name)
            )  # fmt: skip
        v_max = limits.velocity_scale * limits.arm.velocity[j]
        if speed_cap is not None:
            v_max = min(v_max, speed_cap)
        a_max = limits.max_joint_acceleration
        error = goal - ref[j]
        v = error / dt if dt > 0 else 0.0
        step_cap = limits.max_joint_step / dt if dt > 0 else 0.0
        brake_cap = math.sqrt(2.0 * a_max * abs(error))  # still able to stop at the goal
        caps = ((v_max, EventKind.VELOCITY_LIMIT), (step_cap, EventKind.STEP_LIMIT))
        for cap, kind in caps:
            if abs(v) > cap:
                v = math.copysign(cap, v)
                events.append(SafetyEvent(kind, f"{name} {kind.value}: {cap:.3f} rad/s", name))
        v = math.copysign(min(abs(v), max(brake_cap, a_max * dt)), v)
        low_v, high_v = v_prev[j] - a_max * dt, v_prev[j] + a_max * dt
        if not low_v <= v <= high_v:
            v = min(max(v, low_v), high_v)
            v = min(max(v, -min(v_max, step_cap)), min(v_max, step_cap))
            events.append(
                SafetyEvent(EventKind.ACCELERATION_LIMIT, f"{name} acceleration limited", name)
            )
        q = min(max(ref[j] + v * dt, lo), hi)  # position limits win
        out.append(q)
        velocity.append((q - ref[j]) / dt if dt > 0 else 0.0)
    return tuple(out), tuple(velocity)


def limit_hand(
    limits: SafetyLimits,
    target: tuple[float, ...],
    ref: tuple[int, ...],
    dt: float,
    events: list[SafetyEvent],
) -> tuple[int, ...]:
    """Hand pulses one cycle of `dt` s from `ref` towards `target`: clamped into the actuator
    ranges (with the margin), rounded, and moved by at most `max_pulse_rate * dt` pulses."""
    out = []
    max_step = int(math.floor(limits.max_pulse_rate * dt))
    bounds = limits.pulse_bounds()
    for i, a in enumerate(ACTUATORS):
        lo, hi = bounds[i]
        goal = int(round(min(max(target[i], lo), hi)))
        if not lo <= target[i] <= hi:
            events.append(
                SafetyEvent(EventKind.PULSE_LIMIT, f"{a.name} target {target[i]:.0f} pulses "
                            f"clamped to {goal} (accepted {lo}..{hi})", a.name)
            )  # fmt: skip
        start = min(max(ref[i], lo), hi)
        delta = goal - start
        if abs(delta) > max_step:
            delta = max_step if delta > 0 else -max_step
            events.append(
                SafetyEvent(EventKind.PULSE_RATE, f"{a.name} limited to {max_step} pulses", a.name)
            )
        out.append(int(start + delta))
    return tuple(out)


def max_distance(a: tuple[float, ...], b: tuple[float, ...]) -> float:
    """Largest per-joint |a - b| (rad)."""
    return max((abs(x - y) for x, y in zip(a, b, strict=True)), default=0.0)


@dataclass(frozen=True)
class ArmMotion:
    """The arm limiter's clock and continuity guard for one cycle."""

    approaching: bool
    time: float
    epoch: int
    origin: tuple[float, ...] | None

    @classmethod
    def of(cls, state: Any) -> ArmMotion:
        """From a SafetyState."""
        return cls(state.approaching, state.motion_time, state.motion_epoch, state.motion_origin)

    def advanced(
        self,
        limits: SafetyLimits,
        target: tuple[float, ...],
        command: tuple[float, ...],
        dt: float,
    ) -> ArmMotion:
        approaching = self.approaching
        if approaching and max_distance(clamped(limits, target), command) <= (
            limits.continuity_distance
        ):
            approaching = False
        return _replace(self, approaching=approaching, time=self.time + dt)


def clamped(limits: SafetyLimits, q: tuple[float, ...]) -> tuple[float, ...]:
    """`q` (rad) clamped into the enforced joint bounds."""
    return tuple(min(max(v, lo), hi) for v, (lo, hi) in zip(q, limits.joint_bounds(), strict=True))


def start_motion(
    limits: SafetyLimits,
    epoch: int,
    target: tuple[float, ...],
    start: tuple[float, ...],
    events: list[SafetyEvent],
) -> ArmMotion:
    """A new epoch from rest at `start`; the continuity guard engages for a far target."""
    distance = max_distance(clamped(limits, target), start)
    approaching = distance > limits.continuity_distance
    if approaching:
        events.append(
            SafetyEvent(
                EventKind.CONTINUITY,
                f"arm target {distance:.3f} rad from where the arm starts (more than "
                f"{limits.continuity_distance:.3f}): approaching at "
                f"{limits.approach_velocity:.2f} rad/s",
            )
        )
    return ArmMotion(approaching, 0.0, epoch + 1, start)
