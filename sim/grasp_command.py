"""The commanded posture of a grasp: the contact posture plus a preload, and its 7 pulses."""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from numpy.typing import NDArray

from sim.finger_coupling import free_flexion
from sim.hand_spec import (
    ACTUATORS,
    ALL_JOINT_NAMES,
    FINGER_BY_NAME,
    FINGERS,
    FLEX_PULSE_MAX,
    THUMB_ROLL_JOINT,
    THUMB_YAW_JOINT,
    joint_to_pulse,
    pulse_to_joint,
)


def commanded_joints(contact: Mapping[str, float], preload_rad: float) -> dict[str, float]:
    """Every flexion joint `preload_rad` past its contact angle (up to its limit), the thumb's
    yaw and roll where they are: the posture the hand is sent so that, blocked by the part, its
    motors press at their effort limit. Angles in rad by joint name (ALL_JOINT_NAMES)."""
    target = {name: float(contact[name]) for name in ALL_JOINT_NAMES}
    for finger in FINGERS:
        for name, limit in zip(finger.flex_joint_names, finger.flex_limits, strict=True):
            target[name] = min(target[name] + preload_rad, limit)
    return target


def pulses_for(joints: Mapping[str, float]) -> tuple[int, ...]:
    """The 7 pulses of eq. (3) that command a posture: flexion pulse = pulse_max times the
    finger's total flexion over its total range (the coupling's stroke), yaw and roll linear."""
    pulses = []
    for actuator in ACTUATORS:
        if actuator.joint is not None:
            pulses.append(joint_to_pulse(actuator, joints[actuator.joint]))
            continue
        finger = next(f for f in FINGERS if f.name == actuator.finger)
        stroke = sum(joints[n] for n in finger.flex_joint_names) / sum(finger.flex_limits)
        pulses.append(int(round(min(max(stroke, 0.0), 1.0) * FLEX_PULSE_MAX)))
    return tuple(pulses)


def joints_from_pulses(pulses: Sequence[float]) -> dict[str, float]:
    """Display joint angles (rad by name) of an unobstructed hand at 7 pulses (eq. 3 order).

    Flexion pulses drive their finger through the free coupling (sim/finger_coupling.py); thumb
    yaw and roll map linearly (sim/hand_spec.py). Pulses are clamped to each actuator's range.
    """
    if len(pulses) != len(ACTUATORS):
        raise ValueError(f"expected {len(ACTUATORS)} pulses (eq. 3 order), got {len(pulses)}")
    joints: dict[str, float] = {}
    for actuator, pulse in zip(ACTUATORS, pulses, strict=True):
        value = min(max(float(pulse), actuator.pulse_min), actuator.pulse_max)
        if actuator.joint in (THUMB_YAW_JOINT, THUMB_ROLL_JOINT):
            joints[actuator.joint] = pulse_to_joint(actuator, value)
        else:
            finger = FINGER_BY_NAME[actuator.finger]
            q = free_flexion(value / FLEX_PULSE_MAX, finger.flex_limits)
            joints.update(zip(finger.flex_joint_names, q, strict=True))
    return joints


def joint_vector(joints: Mapping[str, float]) -> NDArray[np.float64]:
    """(17,) rad in ALL_JOINT_NAMES order."""
    return np.array([joints[name] for name in ALL_JOINT_NAMES], dtype=np.float64)
