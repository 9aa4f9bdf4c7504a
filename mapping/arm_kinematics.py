"""Forward kinematics and the geometric Jacobian of the SDA5F arm chain of sim/arm_urdf.py.

The chain is read from `sim.arm_urdf.ARM_LINKS` with the joint-origin convention of its URDF
writer: joint 1 sits at the base origin, joint i+1 at `(0, 0, length_i)` in link i's frame
(no rotation), each joint turns about its `axis` in its own link frame, and the `flange` frame
sits at `(0, 0, length_7)` in link 7's frame. All poses are in the arm base frame
(`base_link`), 4x4 float64, metres (docs/conventions.md).

The Jacobian rows are `[v; w]`: linear velocity (m/s) of the tool frame's origin, then angular
velocity (rad/s), both in the base frame, per joint rate (rad/s).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.frames import Matrix4
from sim.arm_urdf import ARM_LINKS, ArmLinkSpec, flange_T_palm


class KinematicsError(ValueError):
    """Joint angles or a pose given to the arm kinematics or IK are malformed or not finite."""


def _skew(v: NDArray[np.float64]) -> NDArray[np.float64]:
    x, y, z = v
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


class ArmKinematics:
    """Forward kinematics and Jacobian of a serial revolute chain, with an optional tool frame.

    `links`: the chain (default the SDA5F arm); `flange_T_tool` (4x4): the tool frame in the
    flange frame (default identity: the tool frame is the flange). Stateless after
    construction, so one instance may be shared between threads.
    """

    def __init__(
        self,
        links: Sequence[ArmLinkSpec] = ARM_LINKS,
        flange_T_tool: ArrayLike | None = None,
    ) -> None:
        if not links:
            raise KinematicsError("a kinematic chain needs at least one link")
        axes = np.array([link.axis for link in links], dtype=np.float64)
        norms = np.linalg.norm(axes, axis=1)
        if not np.all(norms > 0.0):
            raise KinematicsError("every joint axis must be a non-zero vector")
        self._axes = axes / norms[:, None]
        self._axes_col = self._axes[:, :, None]
        lengths = np.array([link.length for link in links], dtype=np.float64)
        # Joint i's origin in its parent frame: the base origin for joint 1, then the parent
        # link's length along the parent's +z (sim/arm_urdf.py build_arm_urdf).
        offsets = np.concatenate([[0.0], lengths[:-1]])
        # origins = cumulative sum of offset_k * parent_z_k, as one matrix product.
        self._accumulate = np.tril(np.broadcast_to(offsets, (len(links), len(links))))
        self._flange_offset = float(lengths[-1])
        k = np.array([_skew(a) for a in self._axes])
        self._k = k
        self._k2 = k @ k
        self._eye = np.broadcast_to(np.eye(3), k.shape).copy()
        self._base_z = np.array([[0.0, 0.0, 1.0]])
        self._eye4 = np.eye(4)
        tool = np.eye(4) if flange_T_tool is None else np.asarray(flange_T_tool, dtype=np.float64)
        if tool.shape != (4, 4) or not np.all(np.isfinite(tool)):
            raise KinematicsError(f"flange_T_tool must be a finite 4x4 matrix, got {tool.shape}")
        self.flange_T_tool: Matrix4 = tool.copy()
        self._tool_rotation = tool[:3, :3].copy()
        self._tool_offset = tool[:3, 3].copy()
        self.joint_count = len(links)
        self.reach_lengths = lengths.copy()
        """Segment lengths (m) between successive joint origins and on to the flange."""

    def _joints(self, q: ArrayLike) -> NDArray[np.float64]:
        angles = np.asarray(q, dtype=np.float64)
        if angles.shape != (self.joint_count,):
            raise KinematicsError(
                f"expected {self.joint_count} joint angles (rad), got shape {angles.shape}"
            )
        if not np.all(np.isfinite(angles)):
            raise KinematicsError(f"joint angles must be finite, got {angles.tolist()}")
        return angles

    def _chain(
        self, q: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """Link orientations (n, 3, 3) and joint origins (n, 3) in the base frame, flange (3,)."""
        s = np.sin(q)[:, None, None]
        c = np.cos(q)[:, None, None]
        r = self._eye + s * self._k + (1.0 - c) * self._k2  # Rodrigues, one matrix per joint
        # Inclusive prefix products r[0] @ ... @ r[i] in log2(n) batched steps (Hillis-Steele).
        step = 1
        n = self.joint_count
        while step < n:
            r[step:] = r[:-step] @ r[step:]
            step *= 2
        # Joint i's origin is offset along its parent's z axis (the base's for joint 1).
        parent_z = np.concatenate([self._base_z, r[:-1, :, 2]])
        origins = self._accumulate @ parent_z
        flange = origins[-1] + self._flange_offset * r[-1, :, 2]
        return r, origins, flange

    def forward(self, q: ArrayLike, tool: bool = False) -> Matrix4:
        """base_T_flange (4x4) at joint angles `q` (n,) rad; base_T_tool if `tool`."""
        r, _, flange = self._chain(self._joints(q))
        pose = self._eye4.copy()
        if tool:
            pose[:3, :3] = r[-1] @ self._tool_rotation
            pose[:3, 3] = flange + r[-1] @ self._tool_offset
        else:
            pose[:3, :3] = r[-1]
            pose[:3, 3] = flange
        return pose

    def base_T_tool(self, q: ArrayLike) -> Matrix4:
        """Pose (4x4) of the tool frame in the base frame at joint angles `q` (n,) rad."""
        return self.forward(q, tool=True)

    def link_poses(self, q: ArrayLike) -> NDArray[np.float64]:
        """base_T_link (n + 1, 4, 4): the n moving links (joint frames), then the flange."""
        r, origins, flange = self._chain(self._joints(q))
        n = self.joint_count
        poses = np.zeros((n + 1, 4, 4))
        poses[:n, :3, :3] = r
        poses[:n, :3, 3] = origins
        poses[n, :3, :3] = r[-1]
        poses[n, :3, 3] = flange
        poses[:, 3, 3] = 1.0
        return poses

    def tool_pose_and_jacobian(
        self, q: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(position (3,) m, rotation (3, 3), Jacobian (6, n)) of the tool frame, one FK pass."""
        r, origins, flange = self._chain(self._joints(q))
        rotation = r[-1] @ self._tool_rotation
        position = flange + r[-1] @ self._tool_offset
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
"""The SDA5F arm with the flange as its tool frame."""

SDA5F_PALM_KINEMATICS = ArmKinematics(flange_T_tool=flange_T_palm())
"""The SDA5F arm with the hand's palm frame (sim.arm_urdf.flange_T_palm) as its tool frame."""


def forward(q: ArrayLike, flange_T_tool: ArrayLike | None = None) -> Matrix4:
    """base_T_flange (4x4) of the SDA5F arm at `q` (7,) rad, or base_T_tool given flange_T_tool."""
    if flange_T_tool is None:
        return SDA5F_KINEMATICS.forward(q)
    return SDA5F_KINEMATICS.forward(q) @ np.asarray(flange_T_tool, dtype=np.float64)


def base_T_palm(q: ArrayLike) -> Matrix4:
    """Pose (4x4) of the hand's palm frame in the arm base frame at `q` (7,) rad."""
    return SDA5F_PALM_KINEMATICS.forward(q, tool=True)


def jacobian(q: ArrayLike, flange_T_tool: ArrayLike | None = None) -> NDArray[np.float64]:
    """Geometric Jacobian (6, 7) of the SDA5F arm's tool frame (default the flange) at `q`."""
    _, rotation, flange_jacobian = SDA5F_KINEMATICS.tool_pose_and_jacobian(q)
    if flange_T_tool is None:
        return flange_jacobian
    offset = rotation @ np.asarray(flange_T_tool, dtype=np.float64)[:3, 3]
    # v_tool = v_flange + w x offset = v_flange - [offset]x w
    tool_jacobian = flange_jacobian.copy()
    tool_jacobian[:3] -= _skew(offset) @ flange_jacobian[3:]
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
