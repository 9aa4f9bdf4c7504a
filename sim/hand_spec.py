"""Dimensions, joints and actuators of the simulated D-Hand 5ST-like five-fingered hand.

All lengths in m, angles in rad. The palm frame (docs/conventions.md): origin at the centre of the
palmar face, +z out of the palm (towards a grasped object), +y from the wrist towards the middle
finger, +x towards the thumb (right hand). Each finger's phalanges extend along the finger's local
+y and flex about its local +x, curling towards its local +z.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

HAND_MODEL_ID = "dhand5st-sim-v1"

FINGER_NAMES: tuple[str, ...] = ("thumb", "index", "middle", "ring", "pinky")
PHALANX_NAMES: tuple[str, ...] = ("proximal", "middle", "distal")


@dataclass(frozen=True)
class PhalanxSpec:
    """One phalanx: a `length` x `width` x `thickness` (m) box, flexing up to `flex_limit` rad."""

    length: float
    width: float
    thickness: float
    flex_limit: float


@dataclass(frozen=True)
class FingerSpec:
    """A finger: base in the palm frame (m), fixed mount rotation about palm z (rad), phalanges."""

    name: str
    base_xyz: tuple[float, float, float]
    mount_yaw: float
    phalanges: tuple[PhalanxSpec, PhalanxSpec, PhalanxSpec]

    @property
    def flex_joint_names(self) -> tuple[str, str, str]:
        return (f"{self.name}_flex1", f"{self.name}_flex2", f"{self.name}_flex3")

    @property
    def link_names(self) -> tuple[str, str, str]:
        return tuple(f"{self.name}_{p}" for p in PHALANX_NAMES)  # type: ignore[return-value]

    @property
    def flex_limits(self) -> tuple[float, float, float]:
        return tuple(p.flex_limit for p in self.phalanges)  # type: ignore[return-value]


@dataclass(frozen=True)
class ActuatorSpec:
    """One of the 7 actuators of eq. (3): integer pulses in [pulse_min, pulse_max].

    A flexion actuator drives the three flexion joints of its finger through the underactuated
    coupling (sim/finger_coupling.py); a thumb yaw/roll actuator drives one joint linearly from
    `joint_min` (at pulse_min) to `joint_max` (at pulse_max), in rad.
    """

    name: str
    pulse_min: int
    pulse_max: int
    finger: str
    joint: str | None = None
    joint_min: float = 0.0
    joint_max: float = 0.0


@dataclass(frozen=True)
class PalmSpec:
    """The palm: a box of width (x) x length (y) x thickness (z), palmar face at z = 0 (m)."""

    width: float
    length: float
    thickness: float


def _deg(value: float) -> float:
    return math.radians(value)


PALM = PalmSpec(width=0.084, length=0.095, thickness=0.026)

# Adult human hand proportions (phalanx lengths after Buchholz et al. 1992, rounded).
_FOUR_FINGER_LIMITS = (_deg(90.0), _deg(100.0), _deg(80.0))
FINGERS: tuple[FingerSpec, ...] = (
    FingerSpec(
        "thumb",
        base_xyz=(0.030, -0.036, 0.0),
        mount_yaw=_deg(-75.0),
        phalanges=(
            PhalanxSpec(0.046, 0.020, 0.018, _deg(80.0)),
            PhalanxSpec(0.034, 0.019, 0.017, _deg(90.0)),
            PhalanxSpec(0.028, 0.018, 0.016, _deg(80.0)),
        ),
    ),
    FingerSpec(
        "index",
        base_xyz=(0.0285, 0.0475, 0.0),
        mount_yaw=0.0,
        phalanges=(
            PhalanxSpec(0.045, 0.016, 0.016, _FOUR_FINGER_LIMITS[0]),
            PhalanxSpec(0.026, 0.016, 0.015, _FOUR_FINGER_LIMITS[1]),
            PhalanxSpec(0.020, 0.015, 0.014, _FOUR_FINGER_LIMITS[2]),
        ),
    ),
    FingerSpec(
        "middle",
        base_xyz=(0.0095, 0.0475, 0.0),
        mount_yaw=0.0,
        phalanges=(
            PhalanxSpec(0.048, 0.016, 0.016, _FOUR_FINGER_LIMITS[0]),
            PhalanxSpec(0.029, 0.016, 0.015, _FOUR_FINGER_LIMITS[1]),
            PhalanxSpec(0.021, 0.015, 0.014, _FOUR_FINGER_LIMITS[2]),
        ),
    ),
    FingerSpec(
        "ring",
        base_xyz=(-0.0095, 0.0475, 0.0),
        mount_yaw=0.0,
        phalanges=(
            PhalanxSpec(0.045, 0.016, 0.016, _FOUR_FINGER_LIMITS[0]),
            PhalanxSpec(0.027, 0.016, 0.015, _FOUR_FINGER_LIMITS[1]),
            PhalanxSpec(0.020, 0.015, 0.014, _FOUR_FINGER_LIMITS[2]),
        ),
    ),
    FingerSpec(
        "pinky",
        base_xyz=(-0.0285, 0.0475, 0.0),
        mount_yaw=0.0,
        phalanges=(
            PhalanxSpec(0.037, 0.014, 0.014, _FOUR_FINGER_LIMITS[0]),
            PhalanxSpec(0.021, 0.014, 0.013, _FOUR_FINGER_LIMITS[1]),
            PhalanxSpec(0.018, 0.013, 0.012, _FOUR_FINGER_LIMITS[2]),
        ),
    ),
)
FINGER_BY_NAME: dict[str, FingerSpec] = {f.name: f for f in FINGERS}

THUMB_YAW_JOINT = "thumb_yaw"
THUMB_ROLL_JOINT = "thumb_roll"
THUMB_YAW_RANGE = (0.0, _deg(50.0))  # 0 = spread sideways, max = adducted towards the index
THUMB_ROLL_RANGE = (0.0, _deg(70.0))  # 0 = curls along palm normal, max = curls towards fingers

FLEX_PULSE_MAX = 3000
YAW_ROLL_PULSE_MAX = 1500

# Eq. (3): u = [Th flx, Idx flx, Mid flx, Rng flx, Pky flx, Th yaw, Th roll].
ACTUATORS: tuple[ActuatorSpec, ...] = (
    ActuatorSpec("thumb_flex", 0, FLEX_PULSE_MAX, "thumb"),
    ActuatorSpec("index_flex", 0, FLEX_PULSE_MAX, "index"),
    ActuatorSpec("middle_flex", 0, FLEX_PULSE_MAX, "middle"),
    ActuatorSpec("ring_flex", 0, FLEX_PULSE_MAX, "ring"),
    ActuatorSpec("pinky_flex", 0, FLEX_PULSE_MAX, "pinky"),
    ActuatorSpec("thumb_yaw", 0, YAW_ROLL_PULSE_MAX, "thumb", THUMB_YAW_JOINT, *THUMB_YAW_RANGE),
    ActuatorSpec("thumb_roll", 0, YAW_ROLL_PULSE_MAX, "thumb", THUMB_ROLL_JOINT, *THUMB_ROLL_RANGE),
)
ACTUATOR_NAMES: tuple[str, ...] = tuple(a.name for a in ACTUATORS)

ALL_JOINT_NAMES: tuple[str, ...] = (THUMB_YAW_JOINT, THUMB_ROLL_JOINT) + tuple(
    j for f in FINGERS for j in f.flex_joint_names
)
ALL_LINK_NAMES: tuple[str, ...] = ("palm",) + tuple(n for f in FINGERS for n in f.link_names)


def pulse_to_joint(actuator: ActuatorSpec, pulse: float) -> float:
    """Joint angle (rad) of a thumb yaw/roll actuator at `pulse` (linear map)."""
    span = actuator.pulse_max - actuator.pulse_min
    fraction = (pulse - actuator.pulse_min) / span
    return actuator.joint_min + fraction * (actuator.joint_max - actuator.joint_min)


def joint_to_pulse(actuator: ActuatorSpec, angle: float) -> int:
    """Nearest integer pulse of a thumb yaw/roll actuator for joint angle `angle` (rad)."""
    fraction = (angle - actuator.joint_min) / (actuator.joint_max - actuator.joint_min)
    pulse = actuator.pulse_min + fraction * (actuator.pulse_max - actuator.pulse_min)
    return int(round(min(max(pulse, actuator.pulse_min), actuator.pulse_max)))
