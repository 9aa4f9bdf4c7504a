"""AT generation speed: trials/s, pre-check rejections/s, time to first caging AT, dynamic
validation time and validations/s, time to the complete (validated) set, peak memory, and the
extraction figures, for components A, B, C with 1 worker and with all workers, on the process
pool and, with `--executor ray`, on Ray tasks next to it in the same run.

    python benchmarks/bench_generation.py [--trials 1500] [--candidates 48] [--repeats 1]
        [--workers 1,2] [--executor process|ray] [--ray-address ADDR] [--json PATH]

Each (component, executor, workers) run happens in a fresh subprocess so peak memory is its own;
a ray run starts a local Ray with `workers` CPUs (its start-up is not timed) or, with
--ray-address, uses that cluster with `workers` tasks in flight. Repeat k runs seed k, so a
run of --repeats N covers seeds 0..N-1; each seed runs every configuration in turn, so slow
drift in the machine's speed hits them alike. Prints medians over seeds (and the slowest
complete set), the all-workers / 1-worker and ray / process ratios of trials/s (the median over
seeds of each seed's paired ratio, with their range), and how many of the sets met the
validation target (their verdict, sim/set_assembly.py).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys


def _one(component: str, workers: int, seed: int, args: argparse.Namespace) -> dict[str, float]:
    """Run one generation in this process and return its figures."""
    from assets import asset_path
    from sim import appliance
    from sim.executors import ExecutorConfig, executor_session
    from sim.generation import GenerationConfig, generate
    from sim.scene_spec import appliance_scene_specs

    spec = appliance_scene_specs(
        appliance.load(asset_path("appliances", "microwave", "microwave.yaml")), [component]
    )[0]
    executor = ExecutorConfig(args.one_executor, args.ray_address)
    config = GenerationConfig(
        trials=args.trials,
        candidates=args.candidates,
        seed=seed,
        workers=workers,
        executor=executor,
    )
    with executor_session(executor, workers):
        at_set = generate(spec, config)
    stats = at_set.stats
    trial_phase = stats.wall_time_s - stats.region_time_s
    rejected = sum(stats.rejected_precheck.values())
    peak_kb = (
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        + resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    )
    validation = stats.validation
    trial_phase -= validation.time_s
    return {
        "trials_per_s": stats.trials_run / trial_phase,
        "validation_time_s": validation.time_s,
        "validations_per_s": validation.candidates / validation.time_s
        if validation.time_s > 0
        else float("nan"),
        "candidates_validated": validation.candidates,
        "candidates_extracting": validation.extracted,
        "precheck_rejections_per_s": rejected / trial_phase,
        "time_to_first_caging_s": stats.time_to_first_caging_s
        if stats.time_to_first_caging_s is not None
        else float("nan"),
        "time_to_complete_set_s": stats.wall_time_s,
        "region_time_s": stats.region_time_s,
        "caging_trials": stats.caging_trials,
        "ats_kept": len(at_set.templates),
        "peak_memory_mb": peak_kb / 1024.0,
        "meets_target": float(validation.verdict.startswith("meets")),
    }


def _run_one(
    component: str, executor: str, workers: int, seed: int, args: argparse.Namespace
) -> dict[str, float]:
    """One (component, executor, workers, seed) run in a fresh subprocess."""
    command = [sys.executable, __file__, "--trials", str(args.trials)]
    command += ["--candidates", str(args.candidates), "--one-executor", executor]
    if args.ray_address:
        command += ["--ray-address", args.ray_address]
    command += ["--one", component, str(workers), str(seed)]
    out = subprocess.run(command, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def _summary(runs: list[dict[str, float]]) -> dict[str, float]:
    """Medians over the seeds' runs, the slowest complete set and the sets meeting target."""
    summary = {k: statistics.median(r[k] for r in runs) for k in runs[0]}
    summary["time_to_complete_set_s_max"] = max(r["time_to_complete_set_s"] for r in runs)
    summary["sets_meeting_target"] = sum(r["meets_target"] for r in runs)
    summary["seeds"] = len(runs)
    return summary


def _paired_ratio(runs: dict[str, list[dict[str, float]]], top: str, bottom: str) -> list[float]:
    """trials/s of `top` over `bottom`, seed by seed (the two ran one after the other)."""
    return [
        a["trials_per_s"] / b["trials_per_s"] for a, b in zip(runs[top], runs[bottom], strict=True)
    ]


def _print_row(component: str, name: str, r: dict[str, float]) -> None:
    executor, workers = name.rsplit("_", 1)
    print(
        f"{component:>4} {executor:>8} {workers:>7} {r['trials_per_s']:9.1f} "
        f"{r['precheck_rejections_per_s']:8.1f} "
        f"{r['time_to_first_caging_s']:10.2f} {r['validation_time_s']:7.2f} "
        f"{r['validations_per_s']:6.2f} "
        f"{r['candidates_extracting']:3.0f}/{r['candidates_validated']:<4.0f} "
        f"{r['time_to_complete_set_s']:7.2f} {r['time_to_complete_set_s_max']:7.2f} "
        f"{r['region_time_s']:8.2f} "
        f"{r['caging_trials']:7.0f} {r['ats_kept']:5.0f} {r['peak_memory_mb']:8.0f} "
        f"{r['sets_meeting_target']:.0f} of {r['seeds']:.0f}"
    )


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--trials", type=int, default=1500)
    parser.add_argument("--candidates", type=int, default=48, help="validated per component")
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--components", default="A,B,C")
    parser.add_argument("--workers", default=None, help="worker counts (default: 1,all cores)")
    parser.add_argument(
        "--executor",
        choices=("process", "ray"),
        default="process",
        help="ray: the process pool's runs and, next to them, the same on Ray",
    )
    parser.add_argument("--ray-address", default=None, help="a Ray cluster (default: local Ray)")
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    parser.add_argument("--one-executor", default="process", help=argparse.SUPPRESS)
    parser.add_argument(
        "--one", nargs=3, metavar=("COMPONENT", "WORKERS", "SEED"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.one:
        component, workers, seed = args.one
        json.dump(_one(component, int(workers), int(seed), args), sys.stdout)
        return 0
    cores = os.cpu_count() or 1
    counts = sorted({int(w) for w in args.workers.split(",")} if args.workers else {1, cores})
    executors = ["process", "ray"] if args.executor == "ray" else ["process"]
    results: dict[str, dict[str, dict[str, float]]] = {}
    print(
        f"AT generation, {args.trials} trials and {args.candidates} validations per component, "
        f"medians over {args.repeats} run(s), {cores} cores, load average "
        f"{os.getloadavg()[0]:.2f} at the start"
    )
    print(
        f"{'comp':>4} {'executor':>8} {'workers':>7} {'trials/s':>9} {'rej/s':>8} "
        f"{'first AT s':>10} {'valid s':>7} {'val/s':>6} {'extract':>8} "
        f"{'set s':>7} {'max s':>7} {'region s':>8} {'caging':>7} {'kept':>5} {'peak MB':>8} "
        "meet target"
    )
    for component in args.components.split(","):
        # Seed by seed, every configuration in turn: a machine whose speed drifts over minutes
        # then slows each configuration alike, and the ratios pair runs made side by side.
        names = [f"{executor}_{workers}" for executor in executors for workers in counts]
        runs: dict[str, list[dict[str, float]]] = {name: [] for name in names}
        for seed in range(args.repeats):
            for name in names:
                executor, workers = name.rsplit("_", 1)
                runs[name].append(_run_one(component, executor, int(workers), seed, args))
        results[component] = {name: _summary(runs[name]) for name in names}
        for name in names:
            _print_row(component, name, results[component][name])
        pairs: dict[str, tuple[str, str]] = {}
        for executor in executors:
            if len(counts) > 1:
                pairs[f"{executor}_{counts[-1]}_over_1"] = (
                    f"{executor}_{counts[-1]}",
                    f"{executor}_1",
                )
        if "ray" in executors:
            for workers in counts:
                pairs[f"ray_over_process_{workers}"] = (f"ray_{workers}", f"process_{workers}")
        ratios: dict[str, float] = {}
        ranges: dict[str, list[float]] = {}
        for key, (top, bottom) in pairs.items():
            per_seed = _paired_ratio(runs, top, bottom)
            ratios[key] = statistics.median(per_seed)
            ranges[key] = [min(per_seed), max(per_seed)]
        results[component]["trials_per_s_ratios"] = ratios
        results[component]["trials_per_s_ratio_ranges"] = ranges
        print(
            f"{component:>4} trials/s ratios (median over seeds of the paired runs, range): "
            + ", ".join(
                f"{k} {v:.2f}x ({ranges[k][0]:.2f}-{ranges[k][1]:.2f})" for k, v in ratios.items()
            )
        )
    if "ray" in executors:
        print("peak MB of a ray run counts the driver only (Ray's workers are not its children)")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "trials": args.trials,
                    "candidates": args.candidates,
                    "repeats": args.repeats,
                    "cores": cores,
                    "load_average_at_start": os.getloadavg(),
                    "ray_address": args.ray_address,
                    "results": results,
                },
                f,
                indent=1,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
