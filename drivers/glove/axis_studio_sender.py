"""Replays a BVH recording as Axis Studio's UDP BVH broadcast (`atconsole emulate glove`)."""

from __future__ import annotations

import argparse
import logging
import socket
import threading
import time
from pathlib import Path

import numpy as np

from drivers.glove import axis_studio_protocol as proto
from drivers.glove import bvh_file
from drivers.glove.axis_skeleton import JOINT_NAMES
from drivers.glove.axis_studio_glove import DEFAULT_BVH_PORT

logger = logging.getLogger(__name__)

FORMATS = ("binary", "string")


def broadcast_layout(bvh: bvh_file.BvhFile) -> bool:
    """Check `bvh` is the 59-joint Axis skeleton in broadcast channel layout; True if with_disp.

    Broadcast layout: every joint lists its 3 position channels (if any) before its 3
    rotation channels; the Hips have both; the other joints all have 3 or all have 6.
    """
    if bvh.joint_names() != JOINT_NAMES:
        raise bvh_file.BvhFileError("BVH file is not the 59-joint Axis Studio skeleton")
    counts = {len(j.channels) for j in bvh.joints[1:]}
    if len(bvh.joints[0].channels) != 6 or len(counts) != 1 or counts.pop() not in (3, 6):
        raise bvh_file.BvhFileError(
            "BVH channels do not follow the broadcast layout (Hips 6, other joints all 3 or all 6)"
        )
    for j in bvh.joints:
        if any("position" in c for c in j.channels[len(j.channels) - 3 :]):
            raise bvh_file.BvhFileError(f"joint {j.name}: position channels must come first")
    return len(bvh.joints[1].channels) == 6


class BvhReplaySender:
    """Sends each BVH frame as one datagram, paced at the file's frame rate (times `speed`)."""

    def __init__(
        self,
        bvh: bvh_file.BvhFile,
        host: str = "127.0.0.1",
        port: int = DEFAULT_BVH_PORT,
        fmt: str = "binary",
        loop: bool = False,
        speed: float = 1.0,
        avatar_name: str = "Avatar00",
    ) -> None:
        if fmt not in FORMATS:
            raise ValueError(f"format must be one of {FORMATS}, got {fmt!r}")
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed}")
        self.bvh = bvh
        self.target = (host, port)
        self.fmt = fmt
        self.loop = loop
        self.period_s = bvh.frame_time / speed
        self.avatar_name = avatar_name
        self.with_disp = broadcast_layout(bvh)
        self._values = bvh.motion.astype(np.float32)
        self.sent = 0

    def datagram(self, frame_index: int) -> bytes:
        """The datagram of broadcast frame `frame_index` (file row frame_index mod n_frames)."""
        packet = proto.BvhPacket(
            avatar_index=0,
            avatar_name=self.avatar_name,
            frame_index=frame_index,
            values=self._values[frame_index % self.bvh.n_frames],
            with_disp=self.with_disp,
            with_ref=False,
        )
        return proto.encode_binary(packet) if self.fmt == "binary" else proto.encode_string(packet)

    def run(self, stop: threading.Event | None = None, max_frames: int | None = None) -> int:
        """Send until the file ends (or forever with `loop`), `stop` is set or `max_frames` sent."""
        total = None if self.loop else self.bvh.n_frames
        if max_frames is not None:
            total = max_frames if total is None else min(total, max_frames)
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            if self.target[0].endswith(".255"):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            t0 = time.monotonic()
            i = 0
            while total is None or i < total:
                if stop is not None and stop.is_set():
                    break
                delay = t0 + i * self.period_s - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                sock.sendto(self.datagram(i), self.target)
                i += 1
                self.sent += 1
        return i


def main(argv: list[str] | None = None) -> int:
    """Replay a BVH file as the Axis Studio broadcast until it ends (or Ctrl-C with --loop)."""
    parser = argparse.ArgumentParser(
        prog="atconsole emulate glove",
        description="Replay a BVH file as Axis Studio UDP broadcast.",
    )
    parser.add_argument(
        "--bvh", type=Path, default=bvh_file.default_demo_bvh_path(), help="BVH recording"
    )
    parser.add_argument("--host", default="127.0.0.1", help="destination address")
    parser.add_argument("--port", type=int, default=DEFAULT_BVH_PORT, help="destination UDP port")
    parser.add_argument("--format", choices=FORMATS, default="binary", help="datagram format")
    parser.add_argument("--loop", action="store_true", help="start over at the end")
    parser.add_argument("--speed", type=float, default=1.0, help="playback speed factor")
    args = parser.parse_args(argv)
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    try:
        sender = BvhReplaySender(
            bvh_file.read(args.bvh), args.host, args.port, args.format, args.loop, args.speed
        )
    except (bvh_file.BvhFileError, ValueError) as e:
        logger.error("%s", e)
        return 2
    logger.info(
        "sending %s (%d frames, %.1f Hz, %s) to udp://%s:%d",
        args.bvh, sender.bvh.n_frames, 1 / sender.period_s, args.format, args.host, args.port,
    )  # fmt: skip
    try:
        sent = sender.run()
    except KeyboardInterrupt:
        sent = sender.sent
    logger.info("sent %d frames", sent)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
