"""Perception Neuron gloves via the Axis Studio BVH broadcast: UDP receiver of the latest frame."""

from __future__ import annotations

import logging
import socket
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from drivers.errors import DriverConfigError, DriverError
from drivers.glove import axis_studio_protocol as proto
from drivers.glove.axis_skeleton import (
    HANDS,
    broadcast_value_count,
    finger_joints,
    hand_angles,
    rotation_offsets,
)
from drivers.glove.glove import GloveDriver, GloveFrame
from drivers.registry import register, reject_unknown_keys
from drivers.worker_thread import WorkerThread

logger = logging.getLogger(__name__)

# Axis Studio's default BVH broadcast destination port (Settings > Broadcasting > BVH, UDP).
# Axis Neuron (the older software) serves BVH on TCP 7001 instead.
DEFAULT_BVH_PORT = 7004

_OFFSETS = {(d, r): rotation_offsets(d, r) for d in (False, True) for r in (False, True)}


def frame_from_packet(
    packet: proto.BvhPacket, hand: str = "right", order: str = "YXZ", stamp: float | None = None
) -> GloveFrame:
    """GloveFrame of one 59-joint broadcast packet; GlovePacketError('layout') otherwise."""
    expected = broadcast_value_count(packet.with_disp, packet.with_ref)
    if len(packet.values) != expected:
        raise proto.GlovePacketError(
            "layout",
            f"{len(packet.values)} values do not match the 59-joint skeleton "
            f"(expected {expected} with displacement={packet.with_disp}, "
            f"reference={packet.with_ref})",
        )
    starts = _OFFSETS[(packet.with_disp, packet.with_ref)][finger_joints(hand)]
    euler = packet.values[starts[..., None] + np.arange(3)]
    theta, abduction, rotation = hand_angles(euler, order, hand)
    return GloveFrame(
        theta_h=theta,
        abduction=abduction,
        thumb_rotation=float(rotation),
        frame_index=packet.frame_index,
        stamp=time.monotonic() if stamp is None else stamp,
    )


@dataclass(frozen=True)
class AxisStudioGloveConfig:
    """Where to listen (bind `host`:`port`, UDP), which hand, avatar and rotation order to use.

    `avatar_index` None takes the first avatar of each datagram. `rotation_order` must match
    Axis Studio's broadcast setting (YXZ by default).
    """

    host: str = "0.0.0.0"
    port: int = DEFAULT_BVH_PORT
    hand: str = "right"
    rotation_order: str = "YXZ"
    avatar_index: int | None = None

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> AxisStudioGloveConfig:
        """Validate a registry config mapping (without its `type` key)."""
        reject_unknown_keys(cls, config, "axis_studio glove")
        cfg = cls(**config)
        if cfg.hand not in HANDS:
            raise DriverConfigError(f"glove hand must be one of {HANDS}, got {cfg.hand!r}")
        if sorted(cfg.rotation_order.upper()) != ["X", "Y", "Z"]:
            raise DriverConfigError(f"rotation_order must permute XYZ, got {cfg.rotation_order!r}")
        if not 0 <= cfg.port <= 65535:
            raise DriverConfigError(f"port must be in 0..65535, got {cfg.port}")
        return cfg


@dataclass(frozen=True)
class GloveStats:
    """Datagrams received, frames accepted, split frames reassembled, drops by reason."""

    received: int
    frames: int
    reassembled: int
    dropped: dict[str, int]


class AxisStudioGlove(GloveDriver):
    """Receives Axis Studio's BVH broadcast (binary or string, auto-detected) on a UDP port.

    Bad datagrams (truncated, oversized, NaN, wrong magic, wrong layout) are counted by
    reason and dropped; a binary frame split over two datagrams is put back together.
    """

    poll_interval = None  # frames are notified as they arrive

    def __init__(self, config: AxisStudioGloveConfig | None = None) -> None:
        self.config = config or AxisStudioGloveConfig()
        self._sock: socket.socket | None = None
        self._worker = WorkerThread("axis-studio-glove")
        self._latest: GloveFrame | None = None
        self._received = 0
        self._frames = 0
        self._reassembled = 0
        self._dropped: Counter[str] = Counter()
        self._partial = b""
        self._string_index = 0

    @property
    def is_connected(self) -> bool:
        return self._worker.started

    @property
    def address(self) -> tuple[str, int]:
        """The bound (host, port); the port is the real one when configured as 0."""
        if self._sock is None:
            raise DriverError("glove receiver is not connected")
        host, port = self._sock.getsockname()[:2]
        return str(host), int(port)

    def connect(self) -> None:
        if self._worker.started:
            return
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((self.config.host, self.config.port))
        except OSError as e:
            sock.close()
            raise DriverError(
                f"cannot listen for the Axis Studio BVH broadcast on UDP "
                f"{self.config.host}:{self.config.port}: {e}"
            ) from e
        sock.settimeout(0.05)
        self._sock = sock
        self._worker.start(self._loop)
        logger.info("listening for Axis Studio BVH broadcast on UDP %s:%d", *self.address)

    def disconnect(self) -> None:
        self._worker.stop(timeout=1.0)
        if self._sock is not None:
            self._sock.close()
            self._sock = None
            logger.info("glove receiver closed")

    def latest_frame(self) -> GloveFrame | None:
        return self._latest

    @property
    def stats(self) -> GloveStats:
        """A snapshot of the counters."""
        return GloveStats(self._received, self._frames, self._reassembled, dict(self._dropped))

    def handle_datagram(self, data: bytes, stamp: float | None = None) -> GloveFrame | None:
        """Process one datagram as the receiver thread does; returns the new frame or None.

        `received` is counted once the datagram is fully handled, so a stats snapshot showing N
        received datagrams also shows every frame and drop they produced.
        """
        now = time.monotonic() if stamp is None else stamp
        try:
            packets = self._decode(data)
            if packets is None:
                return None
            packet = self._select(packets)
            if packet is None:
                self._dropped["other_avatar"] += 1
                return None
            frame = frame_from_packet(packet, self.config.hand, self.config.rotation_order, now)
            self._frames += 1
            self._latest = frame
            self._notify_frame()
            return frame
        except proto.GlovePacketError as e:
            self._dropped[e.reason] += 1
            logger.debug("glove datagram dropped (%s): %s", e.reason, e)
            return None
        finally:
            self._received += 1

    def _decode(self, data: bytes) -> list[proto.BvhPacket] | None:
        if self._partial and not data.startswith(b"\xff\xdd"):
            data, self._partial = self._partial + data, b""
            packets = proto.decode(data)
            self._reassembled += 1
            return packets
        if self._partial:
            self._partial = b""
            self._dropped["truncated"] += 1
        try:
            packets = proto.decode(data, frame_index=self._string_index)
        except proto.GlovePacketError as e:
            if e.reason == "truncated" and data.startswith(b"\xff\xdd") and len(data) >= 64:
                self._partial = bytes(data)  # the rest may come in the next datagram
                return None
            raise
        if data[:2] != b"\xff\xdd":
            self._string_index += 1
        return packets

    def _select(self, packets: list[proto.BvhPacket]) -> proto.BvhPacket | None:
        wanted = self.config.avatar_index
        if wanted is None:
            return packets[0]
        return next((p for p in packets if p.avatar_index == wanted), None)

    def _loop(self) -> None:
        sock = self._sock
        assert sock is not None
        while not self._worker.stopping.is_set():
            try:
                data = sock.recv(65536)
            except TimeoutError:
                continue
            except OSError as e:
                if not self._worker.stopping.is_set():
                    logger.warning("glove receiver stopped: %s", e)
                break
            self.handle_datagram(data)


@register("glove", "axis_studio")
def _build_axis_studio_glove(config: Mapping[str, Any]) -> AxisStudioGlove:
    return AxisStudioGlove(AxisStudioGloveConfig.from_mapping(config))
