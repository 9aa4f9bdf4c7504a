"""Reachable ATs per component in a cell, why the others are not, and a search for a placement.

    python -m server.cli generate --component all --seed 0 --out /tmp/ats.json   # once
    python benchmarks/cell_placement.py --ats /tmp/ats.json [--cell CELL.yaml] [--json PATH]
        [--repeats 3] [--set-size 20]
    python benchmarks/cell_placement.py --ats /tmp/ats.json --search [--write-cell OUT.yaml]

Without `--search`: every set of the AT files is checked in the cell as the console checks it
(server.reachability_runner.check_templates: IK of pre-grasp and grasp inside 5 deg joint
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
import dataclasses
import itertools
import json
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks.bench_reachability import timed_check  # noqa: E402
from drivers.arm.sda5f_limits import SDA5F_LIMITS  # noqa: E402
from mapping.arm_kinematics import ArmKinematics  # noqa: E402
from mapping.frames import invert, se3  # noqa: E402
from mapping.reachability import Reachability, ReachabilityChecker, shrink_limits  # noqa: E402
from operator_ui.cell import CellLayout, default_cell_path, load, pose_entry  # noqa: E402
from sim import appliance as appliance_data  # noqa: E402
from sim import at_file  # noqa: E402
from sim.affordance_template import AffordanceTemplate, ATSet  # noqa: E402
from sim.arm_chain import ARM_LINKS, TORSO_JOINT_XYZ, TORSO_RADIUS  # noqa: E402
from sim.arm_collision import ArmCollisionWorld  # noqa: E402
from sim.scene_spec import SceneSpec, appliance_scene_specs  # noqa: E402

WRIST_LINKS = ("link_6_b", "link_7_t", "tool0")
"""The links fixed by the tool0 pose up to the angle of joint T (and the flange on tool0)."""
T_ANGLES = 37
"""Angles of joint T sampled over its range less the 5 deg margins (2.5 mm apart on the 15 mm
circle joint B's origin runs on about the tool axis)."""


def _approach_poses(template: AffordanceTemplate, step_m: float) -> list[np.ndarray]:
    """Object-frame palm poses of the approach, pre-grasp to grasp, every `step_m`."""
    pregrasp = template.approach.object_T_pregrasp
    grasp = template.object_T_palm
    length = float(np.linalg.norm(grasp[:3, 3] - pregrasp[:3, 3]))
    count = max(1, math.ceil(length / step_m))
    poses = []
    for k in range(count + 1):
        pose = pregrasp.copy()
        pose[:3, 3] = (1.0 - k / count) * pregrasp[:3, 3] + k / count * grasp[:3, 3]
        poses.append(pose if k < count else grasp)
    return poses


class WristBound:
    """Links B and T (and the flange) placed from a palm pose, per T angle, in a component's
    scene (appliance frame): the arm base is put wherever makes tool0 land on the pose."""

    def __init__(self, spec: SceneSpec, cell: CellLayout, step_m: float = 0.01) -> None:
        skip = [link.link_name for link in ARM_LINKS if link.link_name not in WRIST_LINKS]
        parts = [(f"{spec.component} (the grasped part)", spec.target)]
        parts += [(f"{i + 1} of the other parts", b) for i, b in enumerate(spec.obstacles)]
        self.world = ArmCollisionWorld(
            str(cell.arm_urdf_path), np.eye(4), spec.boxes, parts,
            skip_links=["torso_link_b1", *skip],
        )  # fmt: skip
        self.spec = spec
        self.step_m = step_m
        self.palm_T_tool0 = invert(cell.tool0_T_palm)
        self.fk = ArmKinematics()
        limits = shrink_limits(SDA5F_LIMITS, math.radians(5.0))
        self.t_angles = np.linspace(limits.lower[6], limits.upper[6], T_ANGLES)

    def clearance(self, appliance_T_palm: np.ndarray) -> tuple[float, str]:
        """The best clearance (m, negative = depth) of the wrist links over the T angles, and
        what the deepest contact is at the best angle ("" when clear)."""
        best, what = -np.inf, ""
        appliance_T_tool0 = appliance_T_palm @ self.palm_T_tool0
        for angle in self.t_angles:
            q = np.zeros(7)
            q[6] = angle
            base = appliance_T_tool0 @ invert(self.fk.forward(q))
            self.world.set_base_pose(base)
            contact = self.world.first_contact(q)
            if contact is None:
                return 0.0, ""
            if contact.distance > best:
                best, what = contact.distance, contact.describe()
        return best, what

    def check(self, template: AffordanceTemplate) -> dict[str, Any]:
        """The worst approach sample's best clearance: {blocked, wrist_clearance_mm, at_mm,
        contact}."""
        object_poses = _approach_poses(template, self.step_m)
        worst = (np.inf, "", 0.0)
        length = float(np.linalg.norm(object_poses[-1][:3, 3] - object_poses[0][:3, 3]))
        for k, pose in enumerate(object_poses):
            distance, what = self.clearance(self.spec.target.world_T_body @ pose)
            if distance < worst[0]:
                worst = (distance, what, k / (len(object_poses) - 1) * length)
        blocked = worst[0] < 0.0
        return {
            "blocked": blocked,
            "wrist_clearance_mm": round(worst[0] * 1e3, 1),
            "at_mm_of_approach": round(worst[2] * 1e3),
            "contact": worst[1],
        }

    def close(self) -> None:
        self.world.close()


def _robot_base(x: float, y: float, yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return se3(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), [x, y, 0.0])


def placed(cell: CellLayout, x: float, y: float, yaw: float, torso: float) -> CellLayout:
    """The cell with the robot base at (x, y) on the floor turned `yaw` rad, torso `torso`."""
    return dataclasses.replace(cell, world_T_robot_base=_robot_base(x, y, yaw), torso_angle=torso)


def table_overlap(cell: CellLayout, appliance: Any, base_radius: float, margin: float) -> float:
    """How far (m) the robot's footprint circle about the torso axis reaches into the table
    under the appliance (its bottom panel's footprint grown by `margin`); <= 0: clear."""
    bottom = next(p for p in appliance.panels if p.name == "casing_bottom")
    axis = cell.world_T_robot_base @ np.array([*TORSO_JOINT_XYZ[:2], 0.0, 1.0])
    local = invert(cell.world_T_appliance @ bottom.appliance_T_panel) @ axis
    half = np.array(bottom.size[:2]) / 2.0 + margin
    outside = np.maximum(np.abs(local[:2]) - half, 0.0)
    if np.any(outside > 0):
        return base_radius - float(np.linalg.norm(outside))
    return base_radius + float(np.min(half - np.abs(local[:2])))


class Evaluator:
    """Reachability of each component's ATs at many placements: one collision world per
    component, moved to each placement (the check of server.reachability_runner)."""

    def __init__(self, cell: CellLayout, specs: dict[str, SceneSpec], sets: Sequence[ATSet]):
        self.cell = cell
        self.checker = ReachabilityChecker(cell.tool0_T_palm)
        self.sets = list(sets)
        self.specs = specs
        self.worlds = {
            s.component: ArmCollisionWorld.for_scene(
                specs[s.component], str(cell.arm_urdf_path), cell.appliance_T_base
            )
            for s in self.sets
        }

    def evaluate(
        self, cell: CellLayout, skip: dict[str, set[str]] | None = None
    ) -> dict[str, list[Reachability | None]]:
        """Per component, per AT: its reachability (None where `skip` names the AT)."""
        out: dict[str, list[Reachability | None]] = {}
        for at_set in self.sets:
            spec, world = self.specs[at_set.component], self.worlds[at_set.component]
            world.set_base_pose(cell.appliance_T_base)
            base_T_object = invert(cell.appliance_T_base) @ spec.target.world_T_body

            def contact(q: np.ndarray, world: ArmCollisionWorld = world) -> str | None:
                found = world.first_contact(q)
                return None if found is None else found.describe()

            results: list[Reachability | None] = []
            for template in at_set.templates:
                if skip and template.id in skip.get(at_set.component, set()):
                    results.append(None)
                    continue
                grasp = base_T_object @ template.object_T_palm
                pregrasp = base_T_object @ template.approach.object_T_pregrasp
                home = cell.home_arm_positions
                results.append(self.checker.check(pregrasp, grasp, home, contact))
            out[at_set.component] = results
        return out

    def close(self) -> None:
        for world in self.worlds.values():
            world.close()


def _score(results: dict[str, list[Reachability | None]]) -> tuple[float, int]:
    shares, total = [], 0
    for items in results.values():
        if items:
            reached = sum(1 for r in items if r is not None and r.reachable)
            shares.append(reached / len(items))
            total += reached
    return (min(shares) if shares else 0.0, total)


def _grid(centre: float, half: float, count: int) -> list[float]:
    return [float(v) for v in np.linspace(centre - half, centre + half, count)]


def search(
    cell: CellLayout,
    appliance: Any,
    evaluator: Evaluator,
    skip: dict[str, set[str]],
    args: argparse.Namespace,
) -> dict[str, Any]:
    """Coarse grid over (x, y, yaw), then a finer grid around the best `--refine-best`."""
    tried: dict[tuple[float, float, float], tuple[tuple[float, int], dict[str, Any]]] = {}
    skipped_footprint = 0

    def run(xs: list[float], ys: list[float], yaws: list[float]) -> None:
        nonlocal skipped_footprint
        for x, y, yaw in itertools.product(xs, ys, yaws):
            key = (round(x, 4), round(y, 4), round(yaw, 4))
            if key in tried:
                continue
            candidate = placed(cell, x, y, yaw, args.torso)
            if table_overlap(candidate, appliance, args.base_radius, args.table_margin) > 0:
                skipped_footprint += 1
                continue
            results = evaluator.evaluate(candidate, skip)
            reached = {
                c: [t.id for t, r in zip(s.templates, results[c], strict=True) if r and r.reachable]
                for c, s in ((s.component, s) for s in evaluator.sets)
            }
            tried[key] = (_score(results), reached)

    started = time.perf_counter()
    ax, ay, ayaw = args.x_range, args.y_range, args.yaw_range
    run(
        [float(v) for v in np.linspace(ax[0], ax[1], int(ax[2]))],
        [float(v) for v in np.linspace(ay[0], ay[1], int(ay[2]))],
        [math.radians(v) for v in np.linspace(ayaw[0], ayaw[1], int(ayaw[2]))],
    )
    coarse = len(tried)
    step_x = (ax[1] - ax[0]) / max(1, int(ax[2]) - 1)
    step_y = (ay[1] - ay[0]) / max(1, int(ay[2]) - 1)
    step_yaw = math.radians((ayaw[1] - ayaw[0]) / max(1, int(ayaw[2]) - 1))
    best = sorted(tried.items(), key=lambda kv: kv[1][0], reverse=True)[: args.refine_best]
    for (x, y, yaw), _ in best:
        run(_grid(x, step_x / 2, 3), _grid(y, step_y / 2, 3), _grid(yaw, step_yaw / 2, 3))
    ranked = sorted(tried.items(), key=lambda kv: kv[1][0], reverse=True)
    top = [
        {
            "x": k[0], "y": k[1], "yaw_deg": round(math.degrees(k[2]), 2),
            "min_share": v[0][0], "reachable": v[0][1], "reachable_ats": v[1],
        }
        for k, v in ranked[:10]
    ]  # fmt: skip
    return {
        "placements_checked": len(tried),
        "coarse": coarse,
        "skipped_footprint": skipped_footprint,
        "torso_angle": args.torso,
        "seconds": round(time.perf_counter() - started, 1),
        "placements_at_least_half": sum(1 for v in tried.values() if v[0][0] >= 0.5),
        "best": top,
    }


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


def write_cell(cell: CellLayout, source: Path, out: Path, x: float, y: float, yaw: float) -> None:
    """A copy of the cell file `source` with the robot base moved (comments are not kept)."""
    data = yaml.safe_load(source.read_text())
    data["world_T_robot_base"] = pose_entry(_robot_base(x, y, yaw))
    data["torso_angle"] = cell.torso_angle
    for key in ("appliance", "arm_urdf", "hand_urdf"):
        data[key] = os.path.relpath((source.parent / data[key]).resolve(), out.parent.resolve())
    out.write_text(yaml.safe_dump(data, sort_keys=False))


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
