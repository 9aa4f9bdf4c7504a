"""Reachable ATs per component in a cell, why the others are not, and a search for a placement.

    python -m server.cli.main generate --component all --seed 0 --out /tmp/ats.json   # once
    python benchmarks/cell_placement.py --ats /tmp/ats.json [--cell CELL.yaml] [--json PATH]
        [--repeats 3] [--set-size 20]
    python benchmarks/cell_placement.py --ats /tmp/ats.json --search [--write-cell OUT.yaml]

Without `--search`: every set of the AT files is checked in the cell as the console checks it
(server.jobs.reachability.check_templates: IK of pre-grasp and grasp inside 5 deg joint
margins, the approach in 10 mm steps, the arm's links against the housing and the parts), with
the time per set; each unreachable AT is listed with its reason.

Every AT also gets a placement-independent check, the wrist bound: given the palm pose, the
tool0 pose is fixed (the cell's hand mounting) and so are links T and B of the arm up to the
angle of joint T (the B joint lies 0.198 m behind tool0 on the tool axis, 15 mm off it, at an
angle set by joint T). They are placed for every T angle in its range (37 samples) at every
approach sample and checked against the housing and the parts like the arm itself. An AT for
which no T angle clears them at some approach sample is unreachable wherever the robot stands;
`wrist_clearance_mm` is the best (largest) clearance of that worst sample, negative = depth.

`--search`: the robot's floor placement (base x, y and yaw; the torso angle is held at
`--torso`, since the torso link's heading is base yaw + torso angle and only the 45 mm offset
of the torso axis turns with the base alone) over a coarse grid, then a finer grid around the
best few. A placement is skipped when the robot's footprint (a circle of `--base-radius` about
the torso axis, default the torso column's 0.12 m: the base plate below may stand under the
table) overlaps the table under the appliance (the appliance's footprint grown by
`--table-margin`, default 5 cm). Score: the smallest reachable share over the components that
have ATs, then the number reachable. ATs failing the wrist bound count as unreachable at every
placement and are not checked again. The check is the console's (one collision world per
component, moved).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_reachability import timed_check  # noqa: E402
from benchmarks.placement_search import Evaluator, search, write_cell  # noqa: E402
from benchmarks.wrist_bound import WristBound  # noqa: E402
from mapping.reachability import ReachabilityChecker  # noqa: E402
from operator_ui.cell import CellLayout, default_cell_path, load  # noqa: E402
from sim import appliance as appliance_data  # noqa: E402
from sim import at_file  # noqa: E402
from sim.affordance_template import ATSet  # noqa: E402
from sim.arm_chain import TORSO_RADIUS  # noqa: E402
from sim.scene_spec import SceneSpec, appliance_scene_specs  # noqa: E402


def measure(
    cell: CellLayout,
    specs: dict[str, SceneSpec],
    sets: Sequence[ATSet],
    repeats: int,
    set_size: int = 0,
):
    """The console's check of every set in `cell`: reachable share, reasons, time per set (and,
    with `set_size`, of a set of that many ATs made by repeating the set's own)."""
    checker = ReachabilityChecker(cell.tool0_T_palm)
    figures: dict[str, Any] = {}
    for at_set in sets:
        spec = specs[at_set.component]
        results, seconds = timed_check(spec, cell, at_set.templates, checker, repeats)
        count = len(results)
        reachable = sum(r.reachable for r in results)
        padded = None
        if set_size and count:
            templates = [at_set.templates[i % count] for i in range(set_size)]
            padded = timed_check(spec, cell, templates, checker, repeats)[1]
        figures[at_set.component] = {
            "ats": count,
            "reachable": reachable,
            "reachable_share": reachable / count if count else None,
            "seconds_per_set_median": seconds if count else 0.0,
            "seconds_per_at_median": seconds / count if count else 0.0,
            "set_size": set_size if padded is not None else None,
            "seconds_for_set_size_median": padded,
            "per_at": [
                {"id": t.id, "reachable": r.reachable, "reason": r.reason}
                for t, r in zip(at_set.templates, results, strict=True)
            ],
        }
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ats", type=Path, nargs="+", required=True, help="AT files")
    parser.add_argument("--cell", type=Path, default=default_cell_path(), help="cell file")
    parser.add_argument("--repeats", type=int, default=1, help="timed checks per set")
    parser.add_argument(
        "--set-size", type=int, default=0,
        help="also time a set of this many ATs (the component's, repeated), e.g. 20",
    )  # fmt: skip
    parser.add_argument("--json", type=Path, help="also write the figures to this JSON file")
    parser.add_argument("--no-wrist-bound", action="store_true", help="skip the wrist bound")
    parser.add_argument("--search", action="store_true", help="search the robot's placement")
    parser.add_argument("--torso", type=float, default=None, help="torso angle held (rad)")
    parser.add_argument(
        "--x-range", type=float, nargs=3, default=(-0.35, 0.15, 6), metavar=("LO", "HI", "N")
    )
    parser.add_argument(
        "--y-range", type=float, nargs=3, default=(-0.8, 0.2, 6), metavar=("LO", "HI", "N")
    )
    parser.add_argument(
        "--yaw-range", type=float, nargs=3, default=(-90, 90, 7), metavar=("LO", "HI", "N"),
        help="base yaw, degrees",
    )  # fmt: skip
    parser.add_argument("--refine-best", type=int, default=3)
    parser.add_argument(
        "--base-radius", type=float, default=TORSO_RADIUS, help="robot footprint radius (m)"
    )
    parser.add_argument(
        "--table-margin", type=float, default=0.05, help="table beyond the appliance (m)"
    )
    parser.add_argument("--write-cell", type=Path, help="write the best placement's cell file")
    args = parser.parse_args()

    cell = load(args.cell)
    appliance = appliance_data.load(cell.appliance_path)
    specs = {spec.component: spec for spec in appliance_scene_specs(appliance)}
    sets = [s for path in args.ats for s in at_file.load(path) if s.component in specs]
    load_avg = os.getloadavg()
    figures: dict[str, Any] = {
        "cell": str(args.cell),
        "ats": [str(p) for p in args.ats],
        "load_average_1_5_15": [round(v, 2) for v in load_avg],
        "components": measure(cell, specs, sets, max(1, args.repeats), max(0, args.set_size)),
    }
    blocked: dict[str, set[str]] = {}
    if not args.no_wrist_bound:
        for at_set in sets:
            bound = WristBound(specs[at_set.component], cell)
            try:
                entries = figures["components"][at_set.component]["per_at"]
                for entry, template in zip(entries, at_set.templates, strict=True):
                    entry["wrist_bound"] = bound.check(template)
                    if entry["wrist_bound"]["blocked"]:
                        blocked.setdefault(at_set.component, set()).add(template.id)
            finally:
                bound.close()
    for name, f in figures["components"].items():
        share = "-" if f["reachable_share"] is None else f"{f['reachable_share']:.0%}"
        sys.stdout.write(
            f"{name}: {f['reachable']} of {f['ats']} ATs reachable ({share}); "
            f"{f['seconds_per_set_median']:.2f} s per set, "
            f"{f['seconds_per_at_median'] * 1e3:.0f} ms per AT"
            + (
                f"; {f['seconds_for_set_size_median']:.2f} s for {f['set_size']} ATs"
                if f["set_size"]
                else ""
            )
            + f" (median of {max(1, args.repeats)})\n"
        )
        for entry in f["per_at"]:
            line = f"  {entry['id']}: {'reachable' if entry['reachable'] else entry['reason']}"
            if "wrist_bound" in entry:
                w = entry["wrist_bound"]
                line += (
                    f"; wrist bound: {'blocked' if w['blocked'] else 'clear'} "
                    f"({w['wrist_clearance_mm']} mm at {w['at_mm_of_approach']} mm, {w['contact']})"
                    if w["blocked"]
                    else "; wrist bound: clear"
                )
            sys.stdout.write(line + "\n")
    if args.search:
        if args.torso is None:
            args.torso = cell.torso_angle
        evaluator = Evaluator(cell, specs, sets)
        try:
            result = search(cell, appliance, evaluator, blocked, args)
        finally:
            evaluator.close()
        figures["search"] = result
        sys.stdout.write(
            f"search: {result['placements_checked']} placements in {result['seconds']} s "
            f"({result['skipped_footprint']} skipped: footprint on the table); "
            f"{result['placements_at_least_half']} reach at least half of every component's ATs\n"
        )
        for entry in result["best"][:5]:
            sys.stdout.write(
                f"  x {entry['x']:.3f} y {entry['y']:.3f} yaw {entry['yaw_deg']:.1f} deg: "
                f"min share {entry['min_share']:.0%}, {entry['reachable']} reachable "
                f"{entry['reachable_ats']}\n"
            )
        if args.write_cell and result["best"]:
            b = result["best"][0]
            write_cell(cell, args.cell, args.write_cell, b["x"], b["y"], math.radians(b["yaw_deg"]))
    if args.json:
        args.json.write_text(json.dumps(figures, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
