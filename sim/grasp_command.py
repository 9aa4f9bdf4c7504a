"""The commanded posture of a grasp: the contact posture plus a preload, and its 7 pulses."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from sim.hand_spec import (
    ACTUATORS,
    ALL_JOINT_NAMES,
    FINGERS,
    FLEX_PULSE_MAX,
    joint_to_pulse,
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


def joint_vector(joints: Mapping[str, float]) -> NDArray[np.float64]:
    """(17,) rad in ALL_JOINT_NAMES order."""
    return np.array([joints[name] for name in ALL_JOINT_NAMES], dtype=np.float64)
