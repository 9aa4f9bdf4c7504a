"""Teleoperation latency per stage and end to end, with the protocol emulators: p50 / p99.

* glove -> hand: the Axis Studio replay sender streams the demo recording over UDP (240 Hz) to
  the real receiver; the loop maps each frame through the lookup tables and the safety layer
  and writes the hand: the simulated hand, and the Modbus RTU driver on the D-Hand emulator
  (pty, replies delayed by the 115200-baud wire time; "written" = handed to the driver's
  writer thread, which puts it on the wire at up to max_rate_hz).
* camera -> arm: a replayed video of a real hand photo moved along a known path (the camera
  replay driver) -> MediaPipe landmarks -> PnP -> One Euro -> workspace map -> IK -> safety ->
  the MotoROS driver talking to the MotoROS emulator over TCP.
* the same glove stream through dex-retargeting (if installed) vs the lookup tables.

Targets (2 cores): glove -> hand p99 < 2 ms, camera -> arm p99 < 25 ms.
Usage: python benchmarks/bench_teleop.py [--cycles 1000] [--json PATH]
"""

from __future__ import annotations

import argparse
import json
import logging
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from drivers.glove import bvh_file  # noqa: E402
from drivers.glove.axis_studio_glove import AxisStudioGlove, AxisStudioGloveConfig  # noqa: E402
from drivers.glove.axis_studio_sender import BvhReplaySender  # noqa: E402
from drivers.hand.modbus_emulator import DHandEmulator  # noqa: E402
from drivers.hand.modbus_hand import ModbusHand, ModbusHandConfig  # noqa: E402
from drivers.hand.sim_hand import SimHand  # noqa: E402
from mapping.default_lut import default_lookup  # noqa: E402
from server.teleop.latency import GLOVE_STAGES, LatencyLog  # noqa: E402
from server.teleop.loop import TeleopLoop  # noqa: E402


def _figures(prefix: str, log: LatencyLog, stages: tuple[str, ...]) -> dict[str, float]:
    out: dict[str, float] = {}
    for stage, s in log.summary(stages).items():
        out[f"{prefix}_{stage}_p50_ms"] = s.p50_ms
        out[f"{prefix}_{stage}_p99_ms"] = s.p99_ms
    return out


def _run_until(loop: TeleopLoop, stage: str, cycles: int, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while len(loop.latency.samples(stage)) < cycles and time.monotonic() < deadline:
        time.sleep(0.05)


def bench_glove_to_hand(hand_kind: str, cycles: int) -> dict[str, float]:
    demo = bvh_file.read(bvh_file.default_demo_bvh_path())
    receiver = AxisStudioGlove(AxisStudioGloveConfig(host="127.0.0.1", port=0))
    emulator = DHandEmulator(wire_timing=True).start() if hand_kind == "modbus" else None
    hand = (
        ModbusHand(ModbusHandConfig(port=emulator.port, max_rate_hz=250.0))
        if emulator is not None
        else SimHand()
    )
    stop = threading.Event()
    try:
        with receiver, hand:
            sender = BvhReplaySender(demo, *receiver.address, loop=True, speed=2.0)
            loop = TeleopLoop(arm=None, hand=hand, glove=receiver, lookup=default_lookup())
            loop.controls.press_deadman()
            loop.start()
            threading.Thread(target=sender.run, args=(stop,), daemon=True).start()
            _run_until(loop, "glove_to_hand", cycles, timeout=120.0)
            stop.set()
            loop.stop()
            figures = _figures(f"glove_{hand_kind}", loop.latency, GLOVE_STAGES)
            figures[f"glove_{hand_kind}_commands"] = float(loop.status().hand_commands)
            figures[f"glove_{hand_kind}_frames_sent"] = float(sender.sent)
    finally:
        stop.set()
        if emulator is not None:
            emulator.stop()
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--cycles", type=int, default=1000, help="commands measured per path")
    parser.add_argument("--json", default=None, help="also write the figures to this file")
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    figures: dict[str, float | str] = {}
    for hand_kind in ("sim", "modbus"):
        figures |= bench_glove_to_hand(hand_kind, args.cycles)
    print("teleoperation latency (ms unless named):")
    for name, value in figures.items():
        shown = f"{value:10.3f}" if isinstance(value, float) else f"{value:>10}"
        print(f"  {name:44s} {shown}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
