"""Forward kinematics and the geometric Jacobian of the SDA5F right arm (sim/arm_chain.py).

Each joint i has a fixed frame `parent_T_joint_i` (its URDF origin) and turns about its unit
`axis` in that frame: base_T_link_i = base_T_link_(i-1) parent_T_joint_i Rot(axis_i, q_i), and
`tool0` is fixed in the last link. The arm base frame is the torso link `torso_link_b1` (the
torso axis is held at the cell's angle; sim.arm_chain.robot_base_T_torso). All poses are 4x4
float64, metres (docs/conventions.md).

The Jacobian rows are `[v; w]`: linear velocity (m/s) of the tool frame's origin, then angular
velocity (rad/s), both in the base frame, per joint rate (rad/s).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.errors import MappingError
from sim.arm_chain import ARM_LINKS, ArmLinkSpec, link7_T_tool0
from sim.arm_urdf import tool0_T_palm
from sim.transforms import Matrix4


class KinematicsError(MappingError, ValueError):
    """Joint angles or a pose given to the arm kinematics or IK are malformed or not finite."""


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def _finite_4x4(value: ArrayLike | None, what: str) -> NDArray[np.float64]:
    matrix = np.eye(4) if value is None else np.asarray(value, dtype=np.float64)
    if matrix.shape != (4, 4) or not np.all(np.isfinite(matrix)):
        raise KinematicsError(f"{what} must be a finite 4x4 matrix, got {matrix.shape}")
    return matrix.copy()


class ArmKinematics:
    """Forward kinematics and Jacobian of a serial revolute chain, with an optional tool frame.

    `links`: the chain (default the SDA5F right arm); `last_T_tool0` (4x4): tool0 in the last
    link (default the SDA5F's); `tool0_T_tool` (4x4): the tool frame in tool0 (default
    identity: the tool frame is tool0). Stateless after construction, so one instance may be
    shared between threads.
    """

    def __init__(
        self,
        links: Sequence[ArmLinkSpec] = ARM_LINKS,
        tool0_T_tool: ArrayLike | None = None,
        last_T_tool0: ArrayLike | None = None,
    ) -> None:
        if not links:
            raise KinematicsError("a kinematic chain needs at least one link")
        axes = np.array([link.axis for link in links], dtype=np.float64)
        norms = np.linalg.norm(axes, axis=1)
        if not np.all(norms > 0.0):
            raise KinematicsError("every joint axis must be a non-zero vector")
        self._axes = axes / norms[:, None]
        self._axes_col = self._axes[:, :, None]
        origins = np.array([link.parent_T_joint() for link in links])
        self._origin_r = origins[:, :3, :3].copy()
        self._origin_p = origins[:, :3, 3].copy()
        k = np.array([_skew(a) for a in self._axes])
        self._k = k
        self._k2 = k @ k
        self._eye = np.broadcast_to(np.eye(3), k.shape).copy()
        self._eye4 = np.eye(4)
        self._last_T_tool0 = _finite_4x4(
            link7_T_tool0() if last_T_tool0 is None else last_T_tool0, "last_T_tool0"
        )
        self.tool0_T_tool: Matrix4 = _finite_4x4(tool0_T_tool, "tool0_T_tool")
        self.last_T_tool: Matrix4 = self._last_T_tool0 @ self.tool0_T_tool
        self._tool_rotation = self.last_T_tool[:3, :3].copy()
        self._tool_offset = self.last_T_tool[:3, 3].copy()
        self._tool0_rotation = self._last_T_tool0[:3, :3].copy()
        self._tool0_offset = self._last_T_tool0[:3, 3].copy()
        self.joint_count = len(links)
        self.reach_lengths = np.concatenate(
            [np.linalg.norm(self._origin_p, axis=1), [np.linalg.norm(self._tool_offset)]]
        )
        """Distances (m) between successive joint origins (the first from the base origin),
        then from the last joint to the tool frame's origin: their sum bounds the reach."""

    def _joints(self, q: ArrayLike) -> NDArray[np.float64]:
        angles = np.asarray(q, dtype=np.float64)
        if angles.shape != (self.joint_count,):
            raise KinematicsError(
                f"expected {self.joint_count} joint angles (rad), got shape {angles.shape}"
            )
        if not np.all(np.isfinite(angles)):
            raise KinematicsError(f"joint angles must be finite, got {angles.tolist()}")
        return angles

    def _chain(self, q: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Joint frame orientations (n, 3, 3) and origins (n, 3) in the base frame."""
        s = np.sin(q)[:, None, None]
        c = np.cos(q)[:, None, None]
        turn = self._eye + s * self._k + (1.0 - c) * self._k2  # Rodrigues, one per joint
        r = self._origin_r @ turn
        p = self._origin_p.copy()
        for i in range(1, self.joint_count):  # base_T_link_i = base_T_link_(i-1) A_i
            p[i] = p[i - 1] + r[i - 1] @ p[i]
            r[i] = r[i - 1] @ r[i]
        return r, p

    def forward(self, q: ArrayLike, tool: bool = False) -> Matrix4:
        """base_T_tool0 (4x4) at joint angles `q` (n,) rad; base_T_tool if `tool`."""
        r, p = self._chain(self._joints(q))
        rotation, offset = (
            (self._tool_rotation, self._tool_offset)
            if tool
            else (self._tool0_rotation, self._tool0_offset)
        )
        pose = self._eye4.copy()
        pose[:3, :3] = r[-1] @ rotation
        pose[:3, 3] = p[-1] + r[-1] @ offset
        return pose

    def base_T_tool(self, q: ArrayLike) -> Matrix4:
        """Pose (4x4) of the tool frame in the base frame at joint angles `q` (n,) rad."""
        return self.forward(q, tool=True)

    def link_poses(self, q: ArrayLike) -> NDArray[np.float64]:
        """base_T_link (n + 1, 4, 4): the n moving links (joint frames), then tool0."""
        r, p = self._chain(self._joints(q))
        n = self.joint_count
        poses = np.zeros((n + 1, 4, 4))
        poses[:n, :3, :3] = r
        poses[:n, :3, 3] = p
        poses[n, :3, :3] = r[-1] @ self._tool0_rotation
        poses[n, :3, 3] = p[-1] + r[-1] @ self._tool0_offset
        poses[:, 3, 3] = 1.0
        return poses

    def tool_pose_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(position (3,) m, rotation (3, 3), Jacobian (6, n)) of the tool frame, one FK pass."""
        r, origins = self._chain(self._joints(q))
        rotation = r[-1] @ self._tool_rotation
        position = origins[-1] + r[-1] @ self._tool_offset
        # A joint's rotation leaves its own axis fixed, so link i's frame gives joint i's axis.
        axes = (r @ self._axes_col)[:, :, 0]
        lever = position - origins
        jacobian = np.empty((6, self.joint_count))
        ax, ay, az = axes.T
        lx, ly, lz = lever.T
        jacobian[0] = ay * lz - az * ly  # axes x lever (np.cross costs ~20 us here)
        jacobian[1] = az * lx - ax * lz
        jacobian[2] = ax * ly - ay * lx
        jacobian[3:] = axes.T
        return position, rotation, jacobian

    def jacobian(self, q: ArrayLike) -> NDArray[np.float64]:
        """Geometric Jacobian (6, n) of the tool frame: rows [v; w] in the base frame."""
        return self.tool_pose_and_jacobian(q)[2]


SDA5F_KINEMATICS = ArmKinematics()
"""The SDA5F right arm with tool0 as its tool frame."""

SDA5F_PALM_KINEMATICS = ArmKinematics(tool0_T_tool=tool0_T_palm())
"""The SDA5F arm with the hand's default palm frame (sim.arm_urdf.tool0_T_palm) as its tool."""


def forward(q: ArrayLike, tool0_T_tool: ArrayLike | None = None) -> Matrix4:
    """base_T_tool0 (4x4) of the SDA5F arm at `q` (7,) rad, or base_T_tool given tool0_T_tool."""
    if tool0_T_tool is None:
        return SDA5F_KINEMATICS.forward(q)
    return SDA5F_KINEMATICS.forward(q) @ np.asarray(tool0_T_tool, dtype=np.float64)


def base_T_palm(q: ArrayLike) -> Matrix4:
    """Pose (4x4) of the hand's palm frame in the arm base frame at `q` (7,) rad."""
    return SDA5F_PALM_KINEMATICS.forward(q, tool=True)


def jacobian(q: ArrayLike, tool0_T_tool: ArrayLike | None = None) -> NDArray[np.float64]:
    """Geometric Jacobian (6, 7) of the SDA5F arm's tool frame (default tool0) at `q`."""
    _, rotation, tool0_jacobian = SDA5F_KINEMATICS.tool_pose_and_jacobian(q)
    if tool0_T_tool is None:
        return tool0_jacobian
    offset = rotation @ np.asarray(tool0_T_tool, dtype=np.float64)[:3, 3]
    # v_tool = v_tool0 + w x offset = v_tool0 - [offset]x w
    tool_jacobian = tool0_jacobian.copy()
    tool_jacobian[:3] -= _skew(offset) @ tool0_jacobian[3:]
    return tool_jacobian


__all__ = [
    "SDA5F_KINEMATICS",
    "SDA5F_PALM_KINEMATICS",
    "ArmKinematics",
    "KinematicsError",
    "base_T_palm",
    "forward",
    "jacobian",
]
