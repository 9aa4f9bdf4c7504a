"""The robot placement search of benchmarks/cell_placement.py: the base's floor x, y and yaw
over a coarse grid, then a finer grid around the best few, skipping placements whose footprint
stands on the table; scored by the console's own reachability check.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from mapping.reachability import Reachability, ReachabilityChecker
from operator_ui.cell import CellLayout, pose_entry
from sim.affordance_template import ATSet
from sim.arm_chain import TORSO_JOINT_XYZ
from sim.arm_collision import ArmCollisionWorld
from sim.scene_spec import SceneSpec
from sim.transforms import invert, se3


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
    component, moved to each placement (the check of server.jobs.reachability)."""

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


def write_cell(cell: CellLayout, source: Path, out: Path, x: float, y: float, yaw: float) -> None:
    """A copy of the cell file `source` with the robot base moved (comments are not kept)."""
    data = yaml.safe_load(source.read_text())
    data["world_T_robot_base"] = pose_entry(_robot_base(x, y, yaw))
    data["torso_angle"] = cell.torso_angle
    for key in ("appliance", "arm_urdf", "hand_urdf"):
        data[key] = os.path.relpath((source.parent / data[key]).resolve(), out.parent.resolve())
    out.write_text(yaml.safe_dump(data, sort_keys=False))
