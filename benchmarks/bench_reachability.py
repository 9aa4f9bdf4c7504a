"""Reachability of AT sets in a cell: seconds per set and per AT (median), reachable share.

    python -m server.cli.main generate --component all --out /tmp/ats.json   # once
    python benchmarks/bench_reachability.py --ats /tmp/ats.json [--cell CELL.yaml]
        [--repeats 3] [--json PATH]

Each set of the AT file is checked in the cell (default: the shipped one) against the shipped
appliance's housing and parts, `--repeats` times in this process (one core). Prints figures
and the reasons of unreachable ATs; no verdicts.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from collections import Counter
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from mapping.reachability import Reachability, ReachabilityChecker  # noqa: E402
from operator_ui.cell import CellLayout, default_cell_path, load  # noqa: E402
from server.jobs.reachability import check_templates  # noqa: E402
from sim import appliance as appliance_data  # noqa: E402
from sim import at_file  # noqa: E402
from sim.affordance_template import AffordanceTemplate  # noqa: E402
from sim.scene_spec import SceneSpec, appliance_scene_specs  # noqa: E402


def _reason_kind(reason: str) -> str:
    """The reason without its numbers: what kind of failure it is."""
    for kind in ("out of reach", "configuration jump", "not converged", "into", "touching"):
        if kind in reason:
            where = "pre-grasp" if reason.startswith(("pre-grasp", "at the pre-grasp")) else ""
            return f"{kind} {where}".strip()
    return reason


def timed_check(
    spec: SceneSpec,
    cell: CellLayout,
    templates: Sequence[AffordanceTemplate],
    checker: ReachabilityChecker,
    repeats: int,
) -> tuple[list[Reachability], float]:
    """The console's check of `templates` in `cell`, `repeats` times: the last run's results
    and the median seconds per run."""
    times, results = [], []
    for _ in range(repeats):
        started = time.perf_counter()
        results = check_templates(spec, cell, templates, checker)
        times.append(time.perf_counter() - started)
    return results, statistics.median(times)


def measure(ats_path: Path, cell_path: Path, repeats: int) -> dict[str, Any]:
    cell = load(cell_path)
    appliance = appliance_data.load(cell.appliance_path)
    specs = {spec.component: spec for spec in appliance_scene_specs(appliance)}
    checker = ReachabilityChecker(cell.tool0_T_palm)
    figures: dict[str, Any] = {"cell": str(cell_path), "repeats": repeats, "components": {}}
    for at_set in at_file.load(ats_path):
        spec = specs.get(at_set.component)
        if spec is None:
            continue
        results, seconds = timed_check(spec, cell, at_set.templates, checker, repeats)
        count = len(results)
        reachable = sum(r.reachable for r in results)
        figures["components"][at_set.component] = {
            "ats": count,
            "reachable": reachable,
            "reachable_share": reachable / count if count else 0.0,
            "seconds_per_set_median": seconds,
            "seconds_per_at_median": seconds / count if count else 0.0,
            "unreachable_reasons": dict(
                Counter(_reason_kind(r.reason) for r in results if not r.reachable)
            ),
            "first_ats_reachable": [r.reachable for r in results[:5]],
        }
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ats", type=Path, required=True, help="AT file (atconsole generate)")
    parser.add_argument("--cell", type=Path, default=default_cell_path(), help="cell file")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    args = parser.parse_args()
    figures = measure(args.ats, args.cell, max(1, args.repeats))
    for name, f in figures["components"].items():
        sys.stdout.write(
            f"{name}: {f['reachable']} of {f['ats']} ATs reachable "
            f"({f['reachable_share']:.0%}); {f['seconds_per_set_median']:.2f} s per set, "
            f"{f['seconds_per_at_median'] * 1e3:.0f} ms per AT (median of {args.repeats}); "
            f"unreachable: {f['unreachable_reasons'] or 'none'}\n"
        )
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
