"""Arm drivers: the abstract base, the simulated arm, the MotoROS1 driver, its codec, emulator.

Only the PyBullet-free names are re-exported: the simulated arm (`drivers.arm.sim_arm`) and the
emulator (`drivers.arm.motoros_emulator`) load PyBullet and are imported from their modules; the
registry imports a driver's module only when its type is built."""

from drivers.arm.arm import ArmDriver, ArmState, JointTarget
from drivers.arm.motoros_arm import MotorosArm
from drivers.arm.motoros_config import MotorosConfig, MotorosLinkStats
from drivers.arm.motoros_protocol import FrameReader, ProtocolError
from drivers.arm.trajectory_player import JointSegment, TrajectoryPlayer
from sim.arm_limits import SDA5F_JOINT_NAMES, SDA5F_LIMITS, JointLimits

__all__ = [
    "SDA5F_JOINT_NAMES",
    "SDA5F_LIMITS",
    "ArmDriver",
    "ArmState",
    "FrameReader",
    "JointLimits",
    "JointSegment",
    "JointTarget",
    "MotorosArm",
    "MotorosConfig",
    "MotorosLinkStats",
    "ProtocolError",
    "TrajectoryPlayer",
]
