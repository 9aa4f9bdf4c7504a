"""The SDA5F right arm's kinematic figures: torso, joints S..T and tool0 (assets/arm/README.md).

Joint origins (xyz m, rpy rad, URDF convention: the joint frame in its parent link's frame) and
axes (in the joint's own frame) are those of ros-industrial `motoman_sda5f_support`
`arm_macro.xacro` for the right arm (`reflect = -1`), hung from `torso_link_b1`. The torso
joint `torso_joint_b1` turns `torso_link_b1` about the robot base's +z; the console holds it at
a configured angle (the cell's `torso_angle`), so the 7-joint chain starts at the torso link.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.spatial.transform import Rotation

from sim.arm_limits import SDA5F_JOINT_NAMES
from sim.errors import ArmModelError
from sim.transforms import Matrix4, se3

ARM_ROOT_LINK = "torso_link_b1"
"""The arm base frame: the torso link the right arm hangs from (z along the torso axis, up)."""
TOOL0_LINK = "tool0"
"""The tool face of link T: +z out of the face, where the hand's adapter is mounted."""

Vector3 = tuple[float, float, float]
_PI = math.pi
_PLUS_Z: Vector3 = (0.0, 0.0, 1.0)
_MINUS_Z: Vector3 = (0.0, 0.0, -1.0)


@dataclass(frozen=True)
class ArmLinkSpec:
    """One revolute joint and the link it drives.

    `xyz` (m) and `rpy` (rad, fixed-axis roll-pitch-yaw) place the joint frame in the parent
    link's frame at zero angle; `axis` is the joint axis in the joint (= child link) frame.
    `radius` (m) and `mass` (kg) are the link's rough collision/display cylinder, which runs
    from this joint's origin to the next joint's.
    """

    joint_name: str
    link_name: str
    xyz: Vector3
    rpy: Vector3
    axis: Vector3
    radius: float
    mass: float

    def parent_T_joint(self) -> Matrix4:
        """The joint frame (4x4) in the parent link frame at zero angle."""
        return origin_transform(self.xyz, self.rpy)


def origin_transform(xyz: Vector3, rpy: Vector3) -> Matrix4:
    """4x4 of a URDF `<origin xyz rpy>`: rotation R = Rz(yaw) Ry(pitch) Rx(roll), then xyz."""
    return se3(Rotation.from_euler("xyz", rpy).as_matrix(), xyz)


# (xyz, rpy, axis, radius, mass) per joint S..T. The xacro writes 3.14 for the E joint's yaw
# and tool0's pitch where every other figure uses pi; pi is taken (README: uncertain figures).
_JOINTS: tuple[tuple[Vector3, Vector3, Vector3, float, float], ...] = (
    ((0.150, -0.101, 0.1704), (_PI / 2, _PI, 0.0), _MINUS_Z, 0.060, 4.0),  # S
    ((0.0195, 0.0, 0.142), (-_PI / 2, 0.0, -_PI / 2), _PLUS_Z, 0.055, 3.5),  # L
    ((0.0, -0.165, -0.0195), (-_PI / 2, 0.0, _PI), _MINUS_Z, 0.050, 3.0),  # E
    ((-0.085, 0.017, 0.105), (-_PI / 2, 0.0, 0.0), _PLUS_Z, 0.050, 2.5),  # U
    ((-0.134, -0.060, -0.017), (-_PI / 2, 0.0, -_PI / 2), _MINUS_Z, 0.045, 2.0),  # R
    ((0.0, 0.015, -0.136), (0.0, _PI / 2, -_PI / 2), _PLUS_Z, 0.040, 1.5),  # B
    ((0.148, 0.0, 0.015), (-_PI / 2, 0.0, _PI / 2), _MINUS_Z, 0.035, 1.0),  # T
)

ARM_LINKS: tuple[ArmLinkSpec, ...] = tuple(
    ArmLinkSpec(
        f"joint_{i}_{name.lower()}", f"link_{i}_{name.lower()}", xyz, rpy, axis, radius, mass
    )
    for i, (name, (xyz, rpy, axis, radius, mass)) in enumerate(
        zip(SDA5F_JOINT_NAMES, _JOINTS, strict=True), start=1
    )
)
ARM_JOINT_NAMES: tuple[str, ...] = tuple(link.joint_name for link in ARM_LINKS)

TOOL0_XYZ: Vector3 = (0.0, 0.0, -0.05)
TOOL0_RPY: Vector3 = (0.0, _PI, 0.0)

TORSO_JOINT_XYZ: Vector3 = (0.045, 0.0, 0.7296)
"""`torso_joint_b1`'s origin in the robot's `base_link` (m); its axis is base +z."""
TORSO_LIMITS = (-2.957, 2.957)
"""Range of the torso angle (rad)."""
TORSO_RADIUS = 0.12  # m, the torso column's display/collision cylinder, centred on its axis


def link7_T_tool0() -> Matrix4:
    """tool0 (4x4) in link T's frame."""
    return origin_transform(TOOL0_XYZ, TOOL0_RPY)


def robot_base_T_torso(torso_angle: float) -> Matrix4:
    """The torso link (the arm base frame, 4x4) in the robot's base_link at `torso_angle` rad."""
    if not (math.isfinite(torso_angle) and TORSO_LIMITS[0] <= torso_angle <= TORSO_LIMITS[1]):
        raise ArmModelError(
            f"torso angle {torso_angle!r} rad invalid (accepted: {TORSO_LIMITS[0]}.."
            f"{TORSO_LIMITS[1]} rad)"
        )
    c, s = math.cos(torso_angle), math.sin(torso_angle)
    return se3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), TORSO_JOINT_XYZ)


__all__ = [
    "ARM_JOINT_NAMES",
    "ARM_LINKS",
    "ARM_ROOT_LINK",
    "TOOL0_LINK",
    "TORSO_JOINT_XYZ",
    "TORSO_LIMITS",
    "ArmLinkSpec",
    "link7_T_tool0",
    "origin_transform",
    "robot_base_T_torso",
]
