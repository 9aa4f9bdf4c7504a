"""Teleoperation latency per stage and end to end, with the protocol emulators: p50 / p99.

Every emulator runs in its own process (`atconsole emulate ...`), as the devices would; the
loop and its drivers run in this one.

* glove -> hand: the Axis Studio replay sender streams the demo recording over UDP to the real
  receiver; the loop maps each frame through the lookup tables and the safety layer and writes
  the hand: the simulated hand, or the Modbus RTU driver on the D-Hand emulator (pty, replies
  delayed by the 115200-baud wire time). "written" = the driver call returned (the Modbus
  driver's writer thread then puts the frame on the wire at up to max_rate_hz).
* full loop, both channels at once, with the lite and with the full landmark model: glove ->
  Modbus hand as above, and a replayed video of a real hand photo moving on a known path
  (camera replay driver) -> MediaPipe landmarks -> PnP -> One Euro -> workspace map -> IK (in
  the wrist tracking process; `--ik-in-loop`: also with the map and IK in the loop's) ->
  safety -> the MotoROS driver (its writer thread) -> the MotoROS emulator over TCP.
  "written" = send_joint_target returned (MotoROS replied).
* the same glove stream through dex-retargeting (if installed) vs the lookup tables.
* `--recording`: only glove -> simulated hand, with the demonstration recorder off and on in
  alternating rounds of one run (server/demos/recorder.py: every cycle's sample is queued and
  written to an episode file by the writer thread), to measure what recording costs the loop.

Targets (2 cores): glove -> hand p99 < 2 ms, camera -> arm p99 < 25 ms.
Usage: python benchmarks/bench_teleop.py [--cycles 1000] [--ik-in-loop] [--recording [--rounds 3]]
       [--json PATH]
       python benchmarks/bench_teleop.py --table PATH   (the README's tables from that JSON)
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import re
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from assets import asset_path  # noqa: E402
from drivers.arm.motoros_arm import MotorosArm  # noqa: E402
from drivers.arm.motoros_config import MotorosConfig  # noqa: E402
from drivers.camera.synthetic_video import circle_path, write_video  # noqa: E402
from drivers.glove.axis_studio_glove import AxisStudioGlove, AxisStudioGloveConfig  # noqa: E402
from drivers.hand.hand import HandDriver  # noqa: E402
from drivers.hand.modbus_hand import ModbusHand  # noqa: E402
from drivers.hand.modbus_hand_config import ModbusHandConfig  # noqa: E402
from drivers.hand.sim_hand import SimHand  # noqa: E402
from mapping.arm_ik import ArmIK  # noqa: E402
from mapping.arm_kinematics import base_T_palm  # noqa: E402
from mapping.camera_intrinsics import estimate_intrinsics  # noqa: E402
from mapping.default_lut import default_lookup  # noqa: E402
from mapping.workspace import WorkspaceMap  # noqa: E402
from operator_ui import default_cell_path, load_cell  # noqa: E402
from server.demos.recorder import EpisodeRecorder  # noqa: E402
from server.teleop.latency import CAMERA_STAGES, GLOVE_STAGES, LatencyLog  # noqa: E402
from server.teleop.loop import TeleopLoop  # noqa: E402
from server.teleop.tracking_process import TrackingProcess  # noqa: E402
from server.teleop.wrist_channel import WristChannelParts  # noqa: E402
from tests.support.ports import free_port  # noqa: E402

PHOTO = asset_path("camera", "hand_photo.jpg")
HOME_ARM = load_cell(default_cell_path()).home_arm_positions
EMULATE = [sys.executable, "-m", "server.cli.main", "emulate"]


@contextmanager
def _process(args: list[str]) -> Iterator[subprocess.Popen]:
    proc = subprocess.Popen(
        EMULATE + args, cwd=ROOT, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True
    )
    try:
        yield proc
    finally:
        proc.terminate()
        proc.wait(timeout=5.0)


@contextmanager
def _dhand_emulator() -> Iterator[str]:
    """The D-Hand emulator process; yields the pty path it logs."""
    with _process(["dhand", "--wire-timing", "--pulse-rate", "60000"]) as proc:
        assert proc.stderr is not None
        for line in proc.stderr:
            found = re.search(r"port=(\S+)", line)
            if found:
                yield found.group(1)
                return
        raise RuntimeError("the D-Hand emulator exited without a port")


@contextmanager
def _motoros_emulator() -> Iterator[tuple[int, int]]:
    motion, state = free_port(), free_port()
    initial = ",".join(str(q) for q in HOME_ARM)
    # One token: a first joint below zero would otherwise read as an option.
    args = ["motoros", "--motion-port", str(motion), "--state-port", str(state), "--servo-on",
            f"--initial-positions={initial}"]  # fmt: skip
    with _process(args):
        deadline = time.monotonic() + 10.0
        while True:
            try:
                socket.create_connection(("127.0.0.1", state), timeout=0.2).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.05)
        yield motion, state


@contextmanager
def _glove_sender(port: int, speed: float) -> Iterator[None]:
    with _process(["glove", "--port", str(port), "--loop", "--speed", str(speed)]):
        yield


def _figures(prefix: str, log: LatencyLog, stages: tuple[str, ...]) -> dict[str, float]:
    out: dict[str, float] = {}
    summary = log.summary(stages)
    for stage, s in summary.items():
        out[f"{prefix}_{stage}_p50_ms"] = s.p50_ms
        out[f"{prefix}_{stage}_p99_ms"] = s.p99_ms
    out[f"{prefix}_samples"] = float(min((s.count for s in summary.values()), default=0))
    return out


def _run_until(loop: TeleopLoop, stage: str, cycles: int, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while len(loop.latency.samples(stage)) < cycles and time.monotonic() < deadline:
        time.sleep(0.05)


def _glove_only(
    hand: HandDriver, tag: str, cycles: int, episode_dir: Path | None = None
) -> dict[str, float]:
    """Glove -> `hand`; with `episode_dir`, every cycle is recorded there."""
    receiver = AxisStudioGlove(AxisStudioGloveConfig(host="127.0.0.1", port=0))
    recorder = None
    with receiver, hand, _glove_sender(receiver.address[1], speed=2.0):
        loop = TeleopLoop(arm=None, hand=hand, glove=receiver, lookup=default_lookup())
        if episode_dir is not None:
            recorder = EpisodeRecorder(episode_dir, {"benchmark": tag})
            recorder.start()
            loop.set_sink(recorder.offer_cycle)
        loop.controls.press_deadman()
        loop.start()
        _run_until(loop, "glove_to_hand", cycles, timeout=120.0)
        loop.stop()
    figures = _figures(tag, loop.latency, GLOVE_STAGES)
    figures[f"{tag}_frames_received"] = float(receiver.stats.frames)
    if recorder is not None:
        summary = recorder.close()
        for name, value in summary.counts["cycles"].items():
            figures[f"{tag}_recorded_{name}"] = float(value)
    return figures


def bench_recording(cycles: int, rounds: int, work: Path) -> dict[str, float]:
    """glove -> sim hand with recording off and on, alternating, `rounds` times each."""
    off: list[float] = []
    on: list[float] = []
    figures: dict[str, float] = {}
    for r in range(rounds):
        for tag, episode_dir, samples in (("off", None, off), ("on", work / f"ep{r}", on)):
            hand = SimHand()
            result = _glove_only(hand, f"rec_{tag}_{r}", cycles, episode_dir)
            figures |= {k: v for k, v in result.items() if "recorded" in k}
            samples.append(result[f"rec_{tag}_{r}_glove_to_hand_p99_ms"])
            figures[f"rec_{tag}_{r}_glove_to_hand_p50_ms"] = result[
                f"rec_{tag}_{r}_glove_to_hand_p50_ms"
            ]
            figures[f"rec_{tag}_{r}_glove_to_hand_p99_ms"] = samples[-1]
    figures["recording_off_glove_to_hand_p99_ms_median"] = float(np.median(off))
    figures["recording_on_glove_to_hand_p99_ms_median"] = float(np.median(on))
    figures["recording_on_over_off_p99_ratio"] = float(np.median(on) / np.median(off))
    return figures


def bench_glove_to_hand(cycles: int) -> dict[str, float]:
    figures = _glove_only(SimHand(), "glove_sim", cycles)
    with _dhand_emulator() as port:
        hand = ModbusHand(ModbusHandConfig(port=port, max_rate_hz=250.0))
        figures |= _glove_only(hand, "glove_modbus", cycles)
    return figures


def bench_full_loop(
    cycles: int, video_dir: Path, model: str, channel_in_child: bool = True
) -> dict[str, float]:
    """Both channels at once: glove -> Modbus hand and camera -> MotoROS arm; the wrist channel
    (workspace map, IK) in the tracking process (the console's layout) or in the loop's."""
    import cv2

    from mapping.hand_landmarks import HandLandmarkerConfig
    from mapping.wrist_tracker import WristTrackerConfig

    path = circle_path(300, radius_px=40.0, angle_deg=8.0)
    video = write_video(video_dir / "hand.avi", cv2.imread(str(PHOTO)), path, fps=30.0)
    receiver = AxisStudioGlove(AxisStudioGloveConfig(host="127.0.0.1", port=0))
    camera = {"type": "replay", "path": str(video), "loop": True}
    landmarks = HandLandmarkerConfig(model=model)
    parts = WristChannelParts(WorkspaceMap(), ArmIK(), base_T_palm)
    intrinsics = estimate_intrinsics(640, 480, 60.0)
    tracker = WristTrackerConfig(landmarks=landmarks)
    tracking = TrackingProcess(
        camera, intrinsics, tracker, channel=parts if channel_in_child else None
    )
    wrist = tracking.channel if tracking.channel is not None else parts.build()
    with _dhand_emulator() as hand_port, _motoros_emulator() as (motion, state):
        hand = ModbusHand(ModbusHandConfig(port=hand_port, max_rate_hz=250.0))
        arm = MotorosArm(MotorosConfig(host="127.0.0.1", motion_port=motion, state_port=state))
        with receiver, hand, arm, tracking, _glove_sender(receiver.address[1], 1.0):
            loop = TeleopLoop(arm=arm, hand=hand, glove=receiver, lookup=default_lookup(),
                              wrist_source=tracking, wrist=wrist)  # fmt: skip
            loop.controls.press_deadman()
            wrist.engage_clutch()
            reserved = tracking.core is not None and tracking.core.reserved
            loop.start()
            _run_until(loop, "camera_to_arm", cycles, timeout=cycles / 8.0)
            loop.stop()
            status = loop.status()
    tag = f"loop_{model}" if channel_in_child else f"loop_{model}_ik_in_loop"
    figures = _figures(f"{tag}_glove", loop.latency, GLOVE_STAGES)
    figures |= _figures(f"{tag}_camera", loop.latency, CAMERA_STAGES)
    figures[f"{tag}_arm_commands"] = float(status.arm_commands)
    figures[f"{tag}_hand_commands"] = float(status.hand_commands)
    figures[f"{tag}_wrist_observations_superseded"] = float(tracking.superseded)
    figures[f"{tag}_tracking_cpu"] = float(-1 if tracking.cpu is None else tracking.cpu)
    figures[f"{tag}_tracking_core_reserved"] = float(reserved)
    for outcome, count in sorted(wrist.outcomes.items()):
        figures[f"{tag}_wrist_{outcome}"] = float(count)
    for reason, count in sorted(tracking.rejections.items()):
        figures[f"{tag}_tracker_rejected_{reason}"] = float(count)
    for kind, count in sorted(status.safety_counts.items()):
        figures[f"{tag}_safety_{kind}"] = float(count)
    return figures


def bench_dex_retargeting() -> dict[str, float | str]:
    from benchmarks.dex_retargeting_compare import compare, demo_frames

    frames, skeleton = demo_frames()
    dex = compare(frames, default_lookup(), skeleton=skeleton)
    return {k if k.startswith("dex") else f"dex_{k}": v for k, v in dex.items()}


TABLE_PATHS = (
    ("glove_sim_glove_to_hand", "glove -> hand, glove alone, simulated hand"),
    ("glove_modbus_glove_to_hand", "glove -> hand, glove alone, Modbus on the D-Hand emulator"),
    ("loop_lite_glove_glove_to_hand", "glove -> hand (Modbus), camera running, lite model"),
    ("loop_full_glove_glove_to_hand", "glove -> hand (Modbus), camera running, full model"),
    ("loop_lite_camera_camera_to_arm", "camera -> arm (MotoROS), lite model"),
    ("loop_full_camera_camera_to_arm", "camera -> arm (MotoROS), full model"),
    ("loop_lite_ik_in_loop_glove_glove_to_hand", "glove -> hand, lite, IK in the loop's process"),
    ("loop_lite_ik_in_loop_camera_camera_to_arm", "camera -> arm, lite, IK in the loop's process"),
)


def markdown_table(figures: dict[str, float | str]) -> str:
    """The README's tables from the bench's JSON: each path's p50 / p99 (ms), then the camera
    path's stages."""
    lines = ["| path | p50 ms | p99 ms |", "|---|---|---|"]
    for key, label in TABLE_PATHS:
        p50, p99 = figures.get(f"{key}_p50_ms"), figures.get(f"{key}_p99_ms")
        if isinstance(p50, float) and isinstance(p99, float):
            lines.append(f"| {label} | {p50:.2f} | {p99:.2f} |")
    models = [m for m in ("lite", "full") if f"loop_{m}_camera_camera_to_arm_p50_ms" in figures]
    if models:
        lines += ["", "| camera stage | " + " | ".join(f"{m} p50 / p99 ms" for m in models) + " |"]
        lines.append("|---|" + "---|" * len(models))
        for stage in CAMERA_STAGES:
            cells = []
            for m in models:
                p50 = figures.get(f"loop_{m}_camera_{stage}_p50_ms")
                p99 = figures.get(f"loop_{m}_camera_{stage}_p99_ms")
                ok = isinstance(p50, float) and isinstance(p99, float)
                cells.append(f"{p50:.2f} / {p99:.2f}" if ok else "-")
            lines.append(f"| {stage} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--cycles", type=int, default=1000, help="commands measured per path")
    parser.add_argument("--json", default=None, help="also write the figures to this file")
    parser.add_argument(
        "--recording", action="store_true", help="only: glove -> hand, recording off vs on"
    )
    parser.add_argument("--rounds", type=int, default=3, help="--recording: rounds of off + on")
    parser.add_argument(
        "--table", default=None, metavar="JSON", help="only print the README's tables from JSON"
    )
    parser.add_argument(
        "--ik-in-loop",
        action="store_true",
        help="also: the full loop (lite model) with the wrist channel in the loop's process",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.ERROR)
    if args.table:
        print(markdown_table(json.loads(Path(args.table).read_text())))
        return 0
    figures: dict[str, float | str] = {}
    if args.recording:
        with tempfile.TemporaryDirectory() as tmp:
            figures |= bench_recording(args.cycles, args.rounds, Path(tmp))
        figures["load_average_1min"] = os.getloadavg()[0]
    else:
        figures |= bench_glove_to_hand(args.cycles)
        with tempfile.TemporaryDirectory() as tmp:
            for model in ("lite", "full"):  # the console's default landmark model first
                figures |= bench_full_loop(args.cycles, Path(tmp), model)
            if args.ik_in_loop:
                figures |= bench_full_loop(args.cycles, Path(tmp), "lite", channel_in_child=False)
        figures |= bench_dex_retargeting()
    print("teleoperation latency (ms unless named; counts are totals):")
    for name, value in figures.items():
        shown = f"{value:10.3f}" if isinstance(value, float) else f"{value}"
        print(f"  {name:44s} {shown}")
    figures["load_average_1min_at_end"] = os.getloadavg()[0]
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
