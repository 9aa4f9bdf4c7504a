"""Arm kinematics speed: FK, Jacobian and IK solve times (median, p99) in microseconds.

    python benchmarks/bench_ik.py [--samples 1000] [--rate 30] [--seed 0] [--json PATH]

IK targets are the palm poses along a smooth random joint path inside the limits, sampled at
`--rate` Hz (what the teleoperation loop sees): "warm" seeds each solve with the previous
solution, "cold" seeds every solve with the cell's home pose. `measure_ik()` returns the same
figures for other benchmarks (e.g. bench_teleop.py) to import. Prints figures; no verdicts.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mapping.arm_ik import ArmIK  # noqa: E402
from mapping.arm_kinematics import SDA5F_KINEMATICS, SDA5F_PALM_KINEMATICS  # noqa: E402
from sim.arm_limits import SDA5F_LIMITS  # noqa: E402

HOME = (1.45, -1.359, -1.231, -1.099, -0.406, -1.348, 0.041)  # rad, the default cell's


def smooth_joint_path(samples: int, rate_hz: float, seed: int, span: float = 0.8) -> np.ndarray:
    """(samples, 7) rad: per joint a sum of 3 sines (0.03..0.15 Hz) within `span` of its range."""
    lower, upper = np.array(SDA5F_LIMITS.lower), np.array(SDA5F_LIMITS.upper)
    mid, half = (lower + upper) / 2, (upper - lower) / 2
    rng = np.random.default_rng(seed)
    t = np.arange(samples) / rate_hz
    freq = rng.uniform(0.03, 0.15, (7, 3))
    phase = rng.uniform(0, 2 * np.pi, (7, 3))
    amp = rng.uniform(0.3, 1.0, (7, 3))
    waves = np.sin(2 * np.pi * freq[None] * t[:, None, None] + phase[None])
    return mid + span * half * np.einsum("jk,tjk->tj", amp, waves) / amp.sum(axis=1)


def _stats(times_s: list[float]) -> dict[str, float]:
    us = np.array(times_s) * 1e6
    return {"median_us": float(np.median(us)), "p99_us": float(np.percentile(us, 99))}


def _time_calls(function: Callable[[np.ndarray], Any], inputs: np.ndarray) -> dict[str, float]:
    times = []
    for x in inputs:
        start = time.perf_counter()
        function(x)
        times.append(time.perf_counter() - start)
    return _stats(times)


def _solve_run(ik: ArmIK, targets: list[np.ndarray], warm: bool) -> dict[str, float]:
    q = np.array(HOME)
    times, iterations, reachable, restarted, jumps = [], [], 0, 0, []
    for target in targets:
        seed = q if warm else np.array(HOME)
        start = time.perf_counter()
        result = ik.solve(target, seed)
        times.append(time.perf_counter() - start)
        iterations.append(result.iterations)
        reachable += result.reachable
        restarted += result.restarts > 0
        jumps.append(float(np.abs(np.array(result.q) - seed).max()))
        if warm:
            q = np.array(result.q)
    figures = _stats(times)
    figures.update(
        success_rate=reachable / len(targets),
        solves_with_restarts=restarted,
        iterations_median=float(np.median(iterations)),
        iterations_p99=float(np.percentile(iterations, 99)),
        max_joint_jump_rad=float(max(jumps)),
    )
    return figures


def measure_ik(samples: int = 1000, rate_hz: float = 30.0, seed: int = 0) -> dict[str, Any]:
    """FK, Jacobian and IK (warm along the path, cold from home) timings and outcomes."""
    path = smooth_joint_path(samples, rate_hz, seed)
    ik = ArmIK()
    targets = [SDA5F_PALM_KINEMATICS.base_T_tool(q) for q in path]
    random_q = np.random.default_rng(seed).uniform(
        SDA5F_LIMITS.lower, SDA5F_LIMITS.upper, (samples, 7)
    )
    for q in random_q[:50]:  # warm up caches and numpy's dispatch
        SDA5F_PALM_KINEMATICS.tool_pose_and_jacobian(q)
    return {
        "samples": samples,
        "rate_hz": rate_hz,
        "fk_tool0": _time_calls(SDA5F_KINEMATICS.forward, random_q),
        "fk_palm": _time_calls(SDA5F_PALM_KINEMATICS.base_T_tool, random_q),
        "jacobian_palm": _time_calls(SDA5F_PALM_KINEMATICS.jacobian, random_q),
        "fk_and_jacobian_palm": _time_calls(SDA5F_PALM_KINEMATICS.tool_pose_and_jacobian, random_q),
        "ik_warm_trajectory": _solve_run(ik, targets, warm=True),
        "ik_cold_from_home": _solve_run(ik, targets, warm=False),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=1000, help="targets / configurations")
    parser.add_argument("--rate", type=float, default=30.0, help="path sampling rate (Hz)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args(argv)
    results = measure_ik(args.samples, args.rate, args.seed)
    print(f"{'':24s} {'median us':>10s} {'p99 us':>10s}")
    for name, figures in results.items():
        if isinstance(figures, dict):
            print(f"{name:24s} {figures['median_us']:10.1f} {figures['p99_us']:10.1f}")
    for name in ("ik_warm_trajectory", "ik_cold_from_home"):
        f = results[name]
        print(
            f"{name}: success {f['success_rate']:.1%}, {f['solves_with_restarts']} with restarts, "
            f"iterations median {f['iterations_median']:.0f} p99 {f['iterations_p99']:.0f}, "
            f"largest joint jump {f['max_joint_jump_rad']:.2f} rad"
        )
    if args.json:
        args.json.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
