"""Arm drivers: the abstract base, the simulated arm, the MotoROS1 driver, its codec, emulator."""

from drivers.arm import motoros_arm  # noqa: F401  (registers the "motoros" arm type)
from drivers.arm.arm import ArmDriver, ArmState, JointTarget
from drivers.arm.motoros_arm import MotorosArm, MotorosConfig, MotorosLinkStats
from drivers.arm.motoros_emulator import MotorosEmulator
from drivers.arm.motoros_protocol import FrameReader, ProtocolError
from drivers.arm.sim_arm import SimArm, SimArmConfig  # registers "sim"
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
    "MotorosEmulator",
    "MotorosLinkStats",
    "ProtocolError",
    "SimArm",
    "SimArmConfig",
    "TrajectoryPlayer",
]
