"""Teleoperation soak: the whole loop against the device emulators while inputs and devices fail.

In this process: the MotoROS emulator (TCP) and the MotorosArm driver, the D-Hand emulator (a
pty) and the ModbusHand driver, the Axis Studio receiver fed over UDP by a replay sender that
drops 5 % of its datagrams (and makes 0.5 % non-finite), a scripted 30 Hz wrist camera
(workspace map and IK are the real ones) that freezes for 0.2-1 s every ~12 s (once the loop is
moving, and until the watchdog's hold is seen: `freezes_not_held`, target 0) and sees a NaN
pose in 1 % of its frames. Meanwhile: an e-stop every ~30 s (held 1 s, then re-armed), the
clutch released for 0.5 s every ~20 s, the MotoROS motion link dropped once and the Modbus
adapter unplugged once (the loop is then rebuilt on a new hand driver, as a restart would).

Reported: commands built from stale (> 100 ms at decision or at the write), non-finite or
out-of-limit input (target 0), device writes between an e-stop and its re-arm (target 0), the
longest time from the last valid input to the hold it caused (target <= 110 ms), and how many
of the injected faults latched (target: all); also the garbage collector's full runs and its
longest pause (it stops every thread). Timings depend on the machine: the report says
how many cores it had and its load. Usage:

    python benchmarks/soak_teleop.py --minutes 10 [--camera] [--seed 0] [--json PATH]

With `--camera` the wrist comes from the console's camera path (MediaPipe on a replayed video
of a real hand, in the tracking process with the wrist channel) instead of the scripted wrist;
its freezes then drop the tracked observations, and no NaN poses are injected. The emulators
run in this process (the soak reaches into them to inject faults), so its latencies are not
the bench's (benchmarks/bench_teleop.py runs every emulator in its own process).
"""

from __future__ import annotations

import argparse
import gc
import json
import logging
import math
import os
import random
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.soak_rig import SoakRig  # noqa: E402
from operator_ui import default_cell_path, load_cell  # noqa: E402
from server.safety.limits import SafetyLimits  # noqa: E402
from server.teleop.records import WrittenCommand  # noqa: E402

logger = logging.getLogger("soak_teleop")
HOME_ARM = load_cell(default_cell_path()).home_arm_positions


@dataclass
class SoakReport:
    """The soak's figures (times in ms unless named)."""

    seconds: float
    cycles: int = 0
    hand_commands: int = 0
    arm_commands: int = 0
    commands_from_stale_input: int = 0
    commands_from_non_finite_input: int = 0
    commands_out_of_limits: int = 0
    estops: int = 0
    writes_after_estop: int = 0
    stale_input_holds: int = 0
    max_input_to_hold_ms: float = 0.0
    p99_input_to_hold_ms: float = 0.0
    p50_input_to_hold_ms: float = 0.0
    worst_holds: str = ""  # the 3 longest: "t=<s since start>:<ms>"
    camera_freezes: int = 0
    freezes_not_held: int = 0  # a camera freeze with no stale-input hold within 5 s (target 0)
    clutch_toggles: int = 0
    faults_injected: int = 0
    faults_latched: int = 0
    unplanned_faults: int = 0  # latched but not injected (e.g. Modbus timeouts under load)
    stale_at_write: int = 0
    arm_points_starved: int = 0
    glove_datagrams_sent: int = 0
    glove_datagrams_dropped: int = 0
    glove_datagrams_non_finite: int = 0
    wrist_observations: int = 0
    wrist_observations_non_finite: int = 0
    loops_started: int = 0
    full_collections: int = 0  # the garbage collector's generation-2 runs during the soak
    longest_collection_ms: float = 0.0  # it holds the interpreter lock: every thread waits
    camera: str = "scripted"  # the wrist source: "scripted", or "tracked" (--camera)
    glove_to_hand_p50_ms: float = 0.0
    glove_to_hand_p99_ms: float = 0.0
    camera_to_arm_p50_ms: float = 0.0
    camera_to_arm_p99_ms: float = 0.0
    cpu_count: int = 0
    load_average_1min: float = 0.0


def _schedule(seconds: float, rng: random.Random) -> list[tuple[float, str, float]]:
    """(time s, event, parameter s): at least one of each kind, periodic on long runs."""
    events: list[tuple[float, str, float]] = []
    for kind, period, low, high in (
        ("freeze", 12.0, 0.2, 1.0),
        ("clutch", 20.0, 0.5, 0.5),
        ("estop", 30.0, 1.0, 1.0),
    ):
        count = max(1, int(seconds / period))
        slot = seconds / (count + 1)
        for k in range(count):
            at = slot * (k + 0.5) + rng.uniform(0.0, slot / 2)
            hold = rng.uniform(low, high) if seconds >= 30 else min(low, 0.3)
            events.append((at, kind, hold))
    events += [(0.45 * seconds, "link_drop", 0.0), (0.75 * seconds, "unplug", 0.0)]
    return sorted(events)


def _check_command(c: WrittenCommand, limits: SafetyLimits, report: SoakReport) -> None:
    stamps = (c.input_stamp, c.glove_stamp, c.camera_stamp)
    if c.input_stamp is None or not all(s is None or math.isfinite(s) for s in stamps):
        report.commands_from_non_finite_input += 1
        return
    age_at_decision, age_at_write = c.decided_at - c.input_stamp, c.sent_at - c.input_stamp
    if not (
        0.0 <= age_at_decision <= limits.max_input_age and age_at_write <= limits.max_input_age
    ):
        report.commands_from_stale_input += 1
    values = [*(c.arm or ()), *(c.hand or ())]
    if not all(math.isfinite(v) for v in values):
        report.commands_from_non_finite_input += 1
    if c.arm is not None and not all(
        lo <= q <= hi for q, (lo, hi) in zip(c.arm, limits.joint_bounds(), strict=True)
    ):
        report.commands_out_of_limits += 1
    if c.hand is not None and not all(
        lo <= p <= hi for p, (lo, hi) in zip(c.hand, limits.pulse_bounds(), strict=True)
    ):
        report.commands_out_of_limits += 1


def run_soak(seconds: float, seed: int = 0, camera_dir: Path | None = None) -> SoakReport:
    """Run the soak for `seconds` s (with the console's camera path: `camera_dir` holds its
    video); the figures."""
    rng = random.Random(seed)
    rig = SoakRig(rng, camera_dir)
    report = SoakReport(seconds=seconds, camera="scripted" if camera_dir is None else "tracked")
    collections = _CollectionTimer()
    gc.callbacks.append(collections)
    try:
        rig.sender.start()
        rig.start_loop()
        started = rig.started = time.monotonic()
        for at, kind, value in _schedule(seconds, rng):
            wait = started + at - time.monotonic()
            if wait > 0:
                time.sleep(wait)
            logger.info("t=%.1f s: %s %.2f", time.monotonic() - started, kind, value)
            rig.events.append(f"t={time.monotonic() - started:.1f}:{kind}")
            if kind == "freeze":
                report.freezes_not_held += int(not rig.freeze_camera(value))
                report.camera_freezes += 1
            elif kind == "clutch":
                rig.toggle_clutch(value)
                report.clutch_toggles += 1
            elif kind == "estop":
                rig.estop(value)
            else:
                report.faults_injected += 1
                latched = rig.drop_motion_link() if kind == "link_drop" else rig.unplug_hand()
                report.faults_latched += int(latched)
        remaining = started + seconds - time.monotonic()
        if remaining > 0:
            time.sleep(remaining)
    finally:
        gc.callbacks.remove(collections)
        rig.close()
    report.full_collections = collections.full
    report.longest_collection_ms = collections.longest_s * 1e3
    _summarise(rig, report)
    return report


class _CollectionTimer:
    """A `gc.callbacks` entry: counts full collections and times the longest collection."""

    def __init__(self) -> None:
        self.full, self.longest_s, self._started = 0, 0.0, 0.0

    def __call__(self, phase: str, info: dict[str, int]) -> None:
        if phase == "start":
            self._started = time.perf_counter()
            return
        self.longest_s = max(self.longest_s, time.perf_counter() - self._started)
        self.full += int(info["generation"] == 2)


def _summarise(rig: SoakRig, report: SoakReport) -> None:
    delays: list[tuple[float, float]] = []  # (delay s, when monotonic s)
    for loop in rig.loops:
        status = loop.status()
        report.cycles += status.cycles
        report.hand_commands += status.hand_commands
        report.arm_commands += status.arm_commands
        report.stale_at_write += status.stale_at_write
        if loop.arm_writer is not None:
            report.arm_points_starved += loop.arm_writer.stats.starved
        for command in loop.commands:
            _check_command(command, rig.limits, report)
        for hold in loop.holds:
            if hold.reason == "stale_input" and math.isfinite(hold.input_stamp):
                delays.append((hold.at - hold.input_stamp, hold.at))
    report.stale_input_holds = len(delays)
    if delays:
        delays.sort()
        report.max_input_to_hold_ms = delays[-1][0] * 1e3
        report.p99_input_to_hold_ms = delays[min(len(delays) - 1, int(0.99 * len(delays)))][0] * 1e3
        report.p50_input_to_hold_ms = delays[len(delays) // 2][0] * 1e3
        report.worst_holds = " ".join(
            f"t={at - rig.started:.1f}:{d * 1e3:.1f}" for d, at in reversed(delays[-3:])
        )
    report.estops, report.writes_after_estop = rig.estops, rig.writes_after_estop
    report.unplanned_faults = rig.unplanned_faults
    report.glove_datagrams_sent = rig.sender.sent
    report.glove_datagrams_dropped = rig.sender.dropped
    report.glove_datagrams_non_finite = rig.sender.corrupted
    report.wrist_observations = rig.camera.observations
    report.wrist_observations_non_finite = rig.camera.corrupted
    report.loops_started = len(rig.loops)
    for path, stage in (("glove_to_hand", "glove_to_hand"), ("camera_to_arm", "camera_to_arm")):
        summary = rig.latency.summary((stage,)).get(stage)
        if summary is not None:
            setattr(report, f"{path}_p50_ms", summary.p50_ms)
            setattr(report, f"{path}_p99_ms", summary.p99_ms)
    report.cpu_count = os.cpu_count() or 0
    report.load_average_1min = os.getloadavg()[0] if hasattr(os, "getloadavg") else -1.0


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--minutes", type=float, default=10.0, help="how long to run")
    parser.add_argument("--seconds", type=float, default=None, help="overrides --minutes")
    parser.add_argument("--seed", type=int, default=0, help="seeds every injected event")
    parser.add_argument("--json", default=None, help="also write the figures to this file")
    parser.add_argument("-v", "--verbose", action="store_true", help="log each injected event")
    parser.add_argument(
        "--camera",
        action="store_true",
        help="the console's camera path (MediaPipe on a replayed video, the tracking process) "
        "instead of the scripted wrist",
    )
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO if args.verbose else logging.CRITICAL)
    seconds = args.seconds if args.seconds is not None else 60.0 * args.minutes
    with tempfile.TemporaryDirectory() as tmp:
        report = run_soak(seconds, args.seed, Path(tmp) if args.camera else None)
    figures = asdict(report)
    print("teleoperation soak (ms unless named; counts are totals):")
    for name, value in figures.items():
        if isinstance(value, str):
            shown = value
        else:
            shown = f"{value:10.3f}" if isinstance(value, float) else f"{value:10d}"
        print(f"  {name:34s} {shown}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
