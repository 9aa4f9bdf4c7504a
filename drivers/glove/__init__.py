"""Glove drivers: the abstract base, the Axis Studio BVH broadcast receiver and a BVH replay."""

from drivers.glove.axis_studio_glove import (
    DEFAULT_BVH_PORT,
    AxisStudioGlove,
    AxisStudioGloveConfig,
    GloveStats,
    frame_from_packet,
)
from drivers.glove.axis_studio_protocol import BvhPacket, GlovePacketError
from drivers.glove.bvh_file import BvhFile, BvhFileError
from drivers.glove.glove import FINGER_NAMES, GloveDriver, GloveFrame
from drivers.glove.sim_glove import SimGlove, SimGloveConfig

__all__ = [
    "DEFAULT_BVH_PORT",
    "FINGER_NAMES",
    "AxisStudioGlove",
    "AxisStudioGloveConfig",
    "BvhFile",
    "BvhFileError",
    "BvhPacket",
    "GloveDriver",
    "GloveFrame",
    "GlovePacketError",
    "GloveStats",
    "SimGlove",
    "SimGloveConfig",
    "frame_from_packet",
]
