"""The hand driven as the real hand is: one tendon drive per finger, two thumb placement drives.

A flexion drive pulls its finger's tendon with a tension T; the tendon crosses the three flexion
joints with the moment arm r each (the equal-arm coupling of sim/finger_coupling.py), so every
flexion joint gets r * T, less its return spring and sheath damping. The drive is a tendon
position loop under a torque limit that falls along the motor's torque-speed line,
T <= grip * rated * (1 - v / v0) for a closing tendon speed v: commanded past contact, a finger
presses with the grip's share of the rated pull whatever the solver does. The thumb's yaw and
roll are stiff position drives under a torque limit.

PyBullet has no armature and no tendon. The drives' reflected inertia is added to each driven
link's inertia about its joint axis (the link is otherwise unchanged), which is what an armature
is; the tendon coupling is integrated here, explicitly, from the joint states before every step.
PyBullet's own joint motors are switched off (VELOCITY_CONTROL, force 0) and TORQUE_CONTROL is
re-applied before every `stepSimulation`. The figures are in assets/hand/tendon_drive.yaml.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from sim.errors import AssetError
from sim.hand_spec import ALL_JOINT_NAMES, FINGERS, THUMB_ROLL_JOINT, THUMB_YAW_JOINT


@dataclass(frozen=True)
class FlexionDrive:
    """A finger's flexor drive (SI units; the YAML's figures)."""

    rated_tendon_pull_n: float
    moment_arm_m: float
    return_spring_nm_per_rad: tuple[float, float, float]
    return_spring_preload_nm: float
    reflected_inertia_kg_m2: float
    no_load_tendon_speed_m_s: float
    viscous_damping_nm_s_per_rad: float
    servo_stiffness_n_per_m: float

    @property
    def joint_torque_nm(self) -> float:
        """The torque every flexion joint receives at the rated pull (N m)."""
        return self.moment_arm_m * self.rated_tendon_pull_n


@dataclass(frozen=True)
class PlacementDrive:
    """A thumb yaw or roll position drive."""

    rated_torque_nm: float
    stiffness_nm_per_rad: float
    damping_nm_s_per_rad: float
    reflected_inertia_kg_m2: float


@dataclass(frozen=True)
class HandDrive:
    flexion: FlexionDrive
    placement: PlacementDrive

    def flexion_torque_nm(self) -> dict[str, float]:
        """`parameters.flexion_torque_nm` of a set: the torque at rated pull by joint name."""
        return {
            j: round(self.flexion.joint_torque_nm, 9) for f in FINGERS for j in f.flex_joint_names
        }


def _positive(section: dict[str, Any], key: str, where: str) -> float:
    value = section.get(key)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0:
        raise AssetError(f"{where}.{key}: expected a positive number, got {value!r}")
    return float(value)


def load_hand_drive(path: str | Path | None = None) -> HandDrive:
    """The drive figures of assets/hand/tendon_drive.yaml (or `path`); AssetError if malformed."""
    if path is None:
        from assets import asset_path

        path = asset_path("hand", "tendon_drive.yaml")
    try:
        data = yaml.safe_load(Path(path).read_text())
    except (OSError, yaml.YAMLError) as e:
        raise AssetError(f"cannot read the hand drive file {path}: {e}") from e
    if not isinstance(data, dict) or not isinstance(data.get("flexion"), dict):
        raise AssetError(f"{path}: expected the sections 'flexion' and 'thumb_placement'")
    f, t = data["flexion"], data.get("thumb_placement")
    if not isinstance(t, dict):
        raise AssetError(f"{path}: missing the section 'thumb_placement'")
    springs = f.get("return_spring_nm_per_rad")
    if not (isinstance(springs, list) and len(springs) == 3):
        raise AssetError(f"{path}: flexion.return_spring_nm_per_rad must list 3 stiffnesses")
    spring_values = tuple(
        _positive({"k": k}, "k", f"{path}: flexion.return_spring") for k in springs
    )
    return HandDrive(
        FlexionDrive(
            rated_tendon_pull_n=_positive(f, "rated_tendon_pull_n", "flexion"),
            moment_arm_m=_positive(f, "moment_arm_m", "flexion"),
            return_spring_nm_per_rad=spring_values,  # type: ignore[arg-type]
            return_spring_preload_nm=_positive(f, "return_spring_preload_nm", "flexion"),
            reflected_inertia_kg_m2=_positive(f, "reflected_inertia_kg_m2", "flexion"),
            no_load_tendon_speed_m_s=_positive(f, "no_load_tendon_speed_m_s", "flexion"),
            viscous_damping_nm_s_per_rad=_positive(f, "viscous_damping_nm_s_per_rad", "flexion"),
            servo_stiffness_n_per_m=_positive(f, "servo_stiffness_n_per_m", "flexion"),
        ),
        PlacementDrive(
            rated_torque_nm=_positive(t, "rated_torque_nm", "thumb_placement"),
            stiffness_nm_per_rad=_positive(t, "stiffness_nm_per_rad", "thumb_placement"),
            damping_nm_s_per_rad=_positive(t, "damping_nm_s_per_rad", "thumb_placement"),
            reflected_inertia_kg_m2=_positive(t, "reflected_inertia_kg_m2", "thumb_placement"),
        ),
    )


_FLEX = {name: k for k, name in enumerate(ALL_JOINT_NAMES)}
_FINGER_JOINTS = [[_FLEX[j] for j in f.flex_joint_names] for f in FINGERS]
_PLACEMENT = [_FLEX[THUMB_YAW_JOINT], _FLEX[THUMB_ROLL_JOINT]]


class TendonHand:
    """Drives a loaded hand in one PyBullet client. Call `setup` once after loading the hand (it
    adds the reflected inertia and switches the motors off), `command` to set the commanded
    posture and grip, and `apply` before every step."""

    def __init__(
        self, p: Any, client: int, hand_id: int, joint_indices: Sequence[int], drive: HandDrive
    ) -> None:
        self._p, self._client, self._hand = p, client, hand_id
        self._joints = list(joint_indices)
        self.drive = drive
        self._grip = 1.0
        self._stroke_cmd = np.zeros(len(FINGERS))
        self._placement_cmd = np.zeros(2)
        self._springs = np.asarray(drive.flexion.return_spring_nm_per_rad, dtype=np.float64)
        self.last_torques = np.zeros(len(self._joints))
        self.last_tension_n = np.zeros(len(FINGERS))

    def setup(self) -> None:
        p, c = self._p, self._client
        for k, index in enumerate(self._joints):
            inertia = (
                self.drive.placement.reflected_inertia_kg_m2
                if k in _PLACEMENT
                else self.drive.flexion.reflected_inertia_kg_m2
            )
            _add_axis_inertia(p, c, self._hand, index, inertia)
        self.disable_motors()

    def disable_motors(self) -> None:
        """Switch PyBullet's joint motors off (again after a restoreState)."""
        self._p.setJointMotorControlArray(
            self._hand, self._joints, self._p.VELOCITY_CONTROL, forces=[0.0] * len(self._joints),
            physicsClientId=self._client,
        )  # fmt: skip

    def command(self, target_q: NDArray[np.float64], grip: float = 1.0) -> None:
        """Commanded posture `target_q` (17,) rad (ALL_JOINT_NAMES order): each finger's tendon
        stroke r * sum(q) and the thumb's yaw and roll; `grip` in (0, 1] scales the pull limit."""
        if not 0.0 < grip <= 1.0:
            raise ValueError(f"grip must be in (0, 1], got {grip}")
        q = np.asarray(target_q, dtype=np.float64)
        r = self.drive.flexion.moment_arm_m
        self._stroke_cmd = np.array([r * q[j].sum() for j in _FINGER_JOINTS])
        self._placement_cmd = q[_PLACEMENT].copy()
        self._grip = float(grip)

    def torques(self, q: NDArray[np.float64], qd: NDArray[np.float64]) -> NDArray[np.float64]:
        """Joint torques (17,) N m of the drives at joint positions `q` and speeds `qd`."""
        f, t = self.drive.flexion, self.drive.placement
        tau = np.zeros(len(q))
        tension = np.zeros(len(FINGERS))
        for k, joints in enumerate(_FINGER_JOINTS):
            stroke = f.moment_arm_m * q[joints].sum()
            speed = f.moment_arm_m * qd[joints].sum()
            limit = self._grip * f.rated_tendon_pull_n
            limit = min(
                limit, f.rated_tendon_pull_n * max(0.0, 1.0 - speed / f.no_load_tendon_speed_m_s)
            )
            tension[k] = min(
                max(f.servo_stiffness_n_per_m * (self._stroke_cmd[k] - stroke), 0.0), limit
            )
            tau[joints] = (
                f.moment_arm_m * tension[k]
                - self._springs * q[joints]
                - f.return_spring_preload_nm
                - f.viscous_damping_nm_s_per_rad * qd[joints]
            )
        error = self._placement_cmd - q[_PLACEMENT]
        placement = t.stiffness_nm_per_rad * error - t.damping_nm_s_per_rad * qd[_PLACEMENT]
        tau[_PLACEMENT] = np.clip(placement, -t.rated_torque_nm, t.rated_torque_nm)
        self.last_tension_n = tension
        return tau

    def state(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        states = self._p.getJointStates(self._hand, self._joints, physicsClientId=self._client)
        return (
            np.array([s[0] for s in states], dtype=np.float64),
            np.array([s[1] for s in states], dtype=np.float64),
        )

    def apply(self) -> None:
        """Compute and set the drive torques for the next step (call before every step)."""
        q, qd = self.state()
        self.last_torques = self.torques(q, qd)
        self._p.setJointMotorControlArray(
            self._hand, self._joints, self._p.TORQUE_CONTROL, forces=self.last_torques.tolist(),
            physicsClientId=self._client,
        )  # fmt: skip


def _add_axis_inertia(p: Any, client: int, body: int, link: int, inertia: float) -> None:
    """Add `inertia` kg m^2 to `link`'s inertia about its joint axis (an armature). The axis must
    be one of the link's principal axes (true of the hand URDF's boxes)."""
    info = p.getJointInfo(body, link, physicsClientId=client)
    dynamics = p.getDynamicsInfo(body, link, physicsClientId=client)
    axis_link = np.asarray(info[13], dtype=np.float64)
    rotation = np.asarray(p.getMatrixFromQuaternion(dynamics[4]), dtype=np.float64).reshape(3, 3)
    axis_inertial = rotation.T @ axis_link
    principal = int(np.argmax(np.abs(axis_inertial)))
    if abs(axis_inertial[principal]) < 0.999:
        raise AssetError(f"joint {info[1].decode()}: axis not along a principal axis of its link")
    diagonal = list(dynamics[2])
    diagonal[principal] += inertia
    p.changeDynamics(body, link, localInertiaDiagonal=diagonal, physicsClientId=client)
