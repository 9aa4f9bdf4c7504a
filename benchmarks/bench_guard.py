"""Teleoperation collision guard speed: one check of the arm and hand against the housing, in
microseconds (median, p90, p99), in the default cell.

    python benchmarks/bench_guard.py [--samples 500] [--json PATH]

Cases: "free" (the arm along the path above the bay, the hand open: no finger touches a part),
"on a part" (each reachable AT of tests/data/default_cell_ats.json at its grasp joints and
commanded pulses: fingers on the part, so each is stopped by bisection) and "unknown hand"
(pulses None: the hand checked open and closed). Prints figures; no verdicts.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from mapping.reachability import ReachabilityChecker  # noqa: E402
from operator_ui.cell import default_cell_path, load  # noqa: E402
from server.jobs.reachability import check_templates  # noqa: E402
from sim import appliance as appliance_data  # noqa: E402
from sim import at_file  # noqa: E402
from sim.arm_guard import OPEN_HAND, ArmWorkspaceGuard  # noqa: E402
from sim.scene_spec import appliance_scene_specs  # noqa: E402

ATS = ROOT / "tests" / "data" / "default_cell_ats.json"


def _stats(times_s: Sequence[float]) -> dict[str, float]:
    us = np.asarray(times_s) * 1e6
    return {
        "calls": len(us),
        "median_us": float(np.median(us)),
        "p90_us": float(np.percentile(us, 90)),
        "p99_us": float(np.percentile(us, 99)),
    }


def _time(check: Callable[[], Any], samples: int) -> dict[str, float]:
    times = []
    for _ in range(samples):
        start = time.perf_counter()
        check()
        times.append(time.perf_counter() - start)
    return _stats(times)


def measure_guard(samples: int = 500) -> dict[str, Any]:
    cell = load(default_cell_path())
    appliance = appliance_data.load(cell.appliance_path)
    specs = {s.component: s for s in appliance_scene_specs(appliance)}
    guard = ArmWorkspaceGuard.for_appliance(
        str(cell.arm_urdf_path),
        cell.world_T_torso,
        cell.world_T_appliance,
        appliance,
        cell.tool0_T_palm,
    )
    checker = ReachabilityChecker(cell.tool0_T_palm)
    grasps = []
    for at_set in at_file.load(ATS):
        results = check_templates(specs[at_set.component], cell, at_set.templates, checker)
        grasps += [(r.arm_q, t.actuation) for t, r in zip(at_set.templates, results, strict=True)
                   if r.reachable]  # fmt: skip
    home = np.asarray(cell.home_arm_positions)
    offsets = np.random.default_rng(0).uniform(-0.05, 0.05, (samples, 7))
    poses = iter(np.vstack([home + offsets] * 3))
    cycle = iter(grasps * (samples // max(len(grasps), 1) + 1))
    try:
        free = _time(lambda: guard(next(poses), OPEN_HAND), samples)
        on_part = _time(lambda: guard(*next(cycle)), samples)
        unknown = _time(lambda: guard(next(poses), None), samples)
    finally:
        guard.close()
    return {
        "grasps": len(grasps),
        "free": free,
        "on_a_part": on_part,
        "unknown_hand": unknown,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=500, help="checks per case")
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    results = measure_guard(args.samples)
    print(f"{'case':14s} {'median us':>10s} {'p90 us':>10s} {'p99 us':>10s}")
    for name in ("free", "on_a_part", "unknown_hand"):
        f = results[name]
        print(f"{name:14s} {f['median_us']:10.1f} {f['p90_us']:10.1f} {f['p99_us']:10.1f}")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
