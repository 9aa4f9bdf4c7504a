"""AT generation speed: trials/s, pre-check rejections/s, time to first caging AT, dynamic
validation time and validations/s, time to the complete (validated) set, peak memory, and the
extraction figures, for components A, B, C with 1 worker and with all workers.

    python benchmarks/bench_generation.py [--trials 1500] [--repeats 1] [--json PATH]

Each (component, workers) run happens in a fresh subprocess so peak memory is its own. Prints
medians over repeats and the all-workers / 1-worker ratio; no verdicts.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys


def _one(component: str, workers: int, trials: int, seed: int) -> dict[str, float]:
    """Run one generation in this process and return its figures."""
    from assets import asset_path
    from sim import appliance
    from sim.generation import GenerationConfig, appliance_scene_specs, generate

    spec = appliance_scene_specs(
        appliance.load(asset_path("appliances", "microwave", "microwave.yaml")), [component]
    )[0]
    at_set = generate(spec, GenerationConfig(trials=trials, seed=seed, workers=workers))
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
    }


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--trials", type=int, default=1500)
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--components", default="A,B,C")
    parser.add_argument("--json", default=None, help="also write the figures to this JSON file")
    parser.add_argument(
        "--one", nargs=3, metavar=("COMPONENT", "WORKERS", "SEED"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.one:
        component, workers, seed = args.one
        json.dump(_one(component, int(workers), args.trials, int(seed)), sys.stdout)
        return 0
    all_workers = os.cpu_count() or 1
    results: dict[str, dict[str, dict[str, float]]] = {}
    for component in args.components.split(","):
        results[component] = {}
        for workers in sorted({1, all_workers}):
            runs = []
            for repeat in range(args.repeats):
                out = subprocess.run(
                    [
                        sys.executable,
                        __file__,
                        "--trials",
                        str(args.trials),
                        "--one",
                        component,
                        str(workers),
                        str(repeat),
                    ],
                    check=True,
                    capture_output=True,
                    text=True,
                )
                runs.append(json.loads(out.stdout))
            results[component][f"workers_{workers}"] = {
                k: statistics.median(r[k] for r in runs) for k in runs[0]
            }
    print(
        f"AT generation, {args.trials} trials per component, "
        f"medians over {args.repeats} run(s), {all_workers} cores"
    )
    header = (
        f"{'comp':>4} {'workers':>7} {'trials/s':>9} {'rej/s':>8} {'first AT s':>10} "
        f"{'valid s':>7} {'val/s':>6} {'extract':>8} "
        f"{'set s':>7} {'region s':>8} {'caging':>7} {'kept':>5} {'peak MB':>8}"
    )
    print(header)
    for component, by_workers in results.items():
        for name, r in by_workers.items():
            print(
                f"{component:>4} {name.split('_')[1]:>7} {r['trials_per_s']:9.1f} "
                f"{r['precheck_rejections_per_s']:8.1f} "
                f"{r['time_to_first_caging_s']:10.2f} {r['validation_time_s']:7.2f} "
                f"{r['validations_per_s']:6.2f} "
                f"{r['candidates_extracting']:3.0f}/{r['candidates_validated']:<4.0f} "
                f"{r['time_to_complete_set_s']:7.2f} "
                f"{r['region_time_s']:8.2f} "
                f"{r['caging_trials']:7.0f} {r['ats_kept']:5.0f} {r['peak_memory_mb']:8.0f}"
            )
        if all_workers > 1:
            ratio = (
                by_workers[f"workers_{all_workers}"]["trials_per_s"]
                / by_workers["workers_1"]["trials_per_s"]
            )
            results[component]["speedup_trials_per_s"] = {"ratio": ratio}
            print(
                f"{component:>4} speed-up of trials/s, "
                f"{all_workers} workers / 1 worker: {ratio:.2f}x"
            )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(
                {
                    "trials": args.trials,
                    "repeats": args.repeats,
                    "cores": all_workers,
                    "results": results,
                },
                f,
                indent=1,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
