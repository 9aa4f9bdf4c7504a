"""What a generation job tells the operator: its result in one line, and why a set is empty.

Reads the set's statistics defensively (`getattr`): the sim package may add or rename fields.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from sim.affordance_template import ATSet
from sim.physics_scene import BoxObstacle, MeshBody
from sim.scene_spec import SceneSpec

FINGER_THICKNESS_M = 0.016  # the procedural hand's phalanges (sim/hand_spec.py)
SURFACE_SAMPLES = 4000
SAMPLE_SEED = 0


def _stat(stats: object, name: str) -> int | None:
    value = getattr(stats, name, None)
    return int(value) if isinstance(value, (int, float, np.integer)) else None


@dataclass(frozen=True)
class Clearance:
    """The gap (m) between a part and the nearest of its surroundings, which `nearest` names."""

    gap_m: float
    nearest: str


def job_summary(at_set: ATSet, clearance: Clearance | None = None) -> str:
    """'20 ATs from 96 caging of 1500 trials in 41.2 s', or '0 ATs: <why>'."""
    stats = at_set.stats
    count = len(at_set.templates)
    if count == 0:
        return f"0 ATs: {explain_no_ats(stats, clearance)}"
    wall = getattr(stats, "wall_time_s", None)
    took = f" in {wall:.1f} s" if isinstance(wall, (int, float)) else ""
    caging, trials = _stat(stats, "caging_trials"), _stat(stats, "trials_run")
    if caging is None or trials is None:
        return f"{count} ATs{took}"
    validation = getattr(stats, "validation", None)
    verdict = getattr(validation, "verdict", "")
    return f"{count} ATs from {caging} caging of {trials} trials{took}" + (
        f"; {verdict}" if verdict else ""
    )


def explain_no_ats(stats: object, clearance: Clearance | None) -> str:
    """Why a run kept no AT, from its statistics and the part's clearance to its
    surroundings: the operator can move, turn or replace the part accordingly."""
    trials = _stat(stats, "trials_run")
    caging = _stat(stats, "caging_trials")
    entries = _stat(stats, "region_entries")
    drawn = _stat(stats, "samples_drawn")
    counts = getattr(stats, "rejected_precheck", None)
    rejected = {str(k): int(v) for k, v in counts.items() if v} if isinstance(counts, dict) else {}
    if entries == 0:
        reason = "no surface point has room for an open hand (no sampling region)"
    elif trials == 0:
        reason = f"every one of {drawn} sampled hand poses collided before closing"
    elif caging == 0 and trials is not None:
        reason = f"0 caging of {trials} trials"
    elif caging is not None and trials is not None:
        reason = f"{caging} caging of {trials} trials, none kept by the selection"
    else:
        reason = "no AT was kept (the run's statistics do not say why)"
    if rejected and trials != 0:
        total = sum(rejected.values())
        parts = ", ".join(f"{k} {v}" for k, v in sorted(rejected.items()))
        reason += f" ({total} sampled poses rejected before closing: {parts})"
    return reason + clearance_clause(clearance)


def clearance_clause(clearance: Clearance | None) -> str:
    """'; the part sits 8 mm from the walls: no room for the fingers' when it is tight."""
    if clearance is None or clearance.gap_m >= FINGER_THICKNESS_M:
        return ""
    if clearance.gap_m <= 0.0005:
        return f"; the part touches or cuts into {clearance.nearest}: move it clear"
    return (
        f"; the part sits {clearance.gap_m * 1000:.0f} mm from {clearance.nearest}: no room for "
        f"the fingers ({FINGER_THICKNESS_M * 1000:.0f} mm thick)"
    )


def surface_points(body: MeshBody, count: int) -> NDArray[np.float64]:
    """Vertices and area-uniform surface samples of a body, world frame (N, 3) m."""
    mesh = trimesh.Trimesh(body.vertices, body.faces, process=False)
    rng = np.random.default_rng(SAMPLE_SEED)
    samples, _ = trimesh.sample.sample_surface(mesh, count, seed=rng)
    local = np.vstack([np.asarray(body.vertices, dtype=np.float64), samples])
    return local @ body.world_T_body[:3, :3].T + body.world_T_body[:3, 3]


def box_distance(points: NDArray[np.float64], box: BoxObstacle) -> float:
    """Smallest signed distance (m) from `points` (N, 3) to a box (negative inside)."""
    local = (points - box.world_T_box[:3, 3]) @ box.world_T_box[:3, :3]
    q = np.abs(local) - np.asarray(box.size) / 2
    outside = np.linalg.norm(np.maximum(q, 0.0), axis=1)
    inside = np.minimum(q.max(axis=1), 0.0)
    return float((outside + inside).min())


def part_clearance(spec: SceneSpec) -> Clearance | None:
    """Approximate gap between the part and the nearest housing panel or other part, from
    surface samples (a few mm of sampling error); None when the part stands free."""
    if not spec.boxes and not spec.obstacles:
        return None
    points = surface_points(spec.target, SURFACE_SAMPLES)
    gaps = [Clearance(box_distance(points, box), "the walls") for box in spec.boxes]
    for body in spec.obstacles:
        distance, _ = cKDTree(surface_points(body, SURFACE_SAMPLES)).query(points, k=1)
        gaps.append(Clearance(float(distance.min()), "another part"))
    nearest = min(gaps, key=lambda c: c.gap_m)
    return Clearance(max(0.0, nearest.gap_m), nearest.nearest)


__all__ = [
    "Clearance",
    "box_distance",
    "clearance_clause",
    "explain_no_ats",
    "job_summary",
    "part_clearance",
    "surface_points",
]
