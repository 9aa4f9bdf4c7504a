"""The upload form's default position: a spot in the appliance clear of its housing and parts.

Boxes bound the housing's panels and the parts (axis-aligned in the appliance frame, so a spot
clear of them is clear of what they bound); the spot is the centre of a PROBE_M cube, on a
STEP_M grid within the housing's bounds, that can be lifted straight up (+z, the form's default
extraction direction) without meeting anything, as far from everything as the grid allows (the
highest such spot on a tie).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from server.console.runtime import ConsoleRuntime
from server.uploads.preview import placed_parts
from sim.appliance import Panel
from sim.physics_scene import MeshBody

PROBE_M = 0.05  # the part the spot is chosen for: a 5 cm cube
STEP_M = 0.01
TIE_M = 0.001  # clearances this close count as equal

Boxes = NDArray[np.float64]  # (K, 2, 3): each box's low and high corner


def _panel_box(panel: Panel) -> NDArray[np.float64]:
    corners = np.array(np.meshgrid(*[(-s / 2, s / 2) for s in panel.size])).reshape(3, -1).T
    world = corners @ panel.appliance_T_panel[:3, :3].T + panel.appliance_T_panel[:3, 3]
    return np.stack([world.min(axis=0), world.max(axis=0)])


def _part_box(body: MeshBody) -> NDArray[np.float64]:
    world = np.asarray(body.vertices) @ body.world_T_body[:3, :3].T + body.world_T_body[:3, 3]
    return np.stack([world.min(axis=0), world.max(axis=0)])


def free_spot(
    panels: Sequence[Panel], parts: Sequence[tuple[str, MeshBody]], probe_m: float = PROBE_M
) -> tuple[float, float, float]:
    """The centre (m, appliance frame) of the free spot for a `probe_m` cube; with no panel,
    the origin. When no spot lifts out clear, the one farthest from everything."""
    if not panels:
        return (0.0, 0.0, 0.0)
    housing = np.stack([_panel_box(p) for p in panels])
    parts_boxes = np.array([_part_box(b) for _, b in parts]).reshape(-1, 2, 3)
    boxes = np.concatenate([housing, parts_boxes])
    half = probe_m / 2
    low, high = housing[:, 0].min(axis=0) + half, housing[:, 1].max(axis=0) - half
    axes = [
        np.arange(np.ceil(lo / STEP_M), np.floor(hi / STEP_M) + 1) * STEP_M if lo <= hi else [mid]
        for lo, hi, mid in zip(low, high, (low + high) / 2, strict=True)
    ]
    centres = np.array(np.meshgrid(*axes, indexing="ij")).reshape(3, -1).T  # (N, 3)
    beyond = boxes[None, :, 0] - (centres[:, None] + half)  # (N, K, 3): box past the cube
    before = centres[:, None] - half - boxes[None, :, 1]  # box short of the cube, per axis
    gaps = np.maximum(np.maximum(beyond, before), 0.0)
    clearance = np.linalg.norm(gaps, axis=2).min(axis=1)
    overhead = np.all(gaps[:, :, :2] == 0, axis=2) & (before[:, :, 2] < 0)  # not under it
    lifts_out = ~overhead.any(axis=1)
    candidates = np.flatnonzero(lifts_out) if lifts_out.any() else np.arange(len(centres))
    best = clearance[candidates].max()
    tied = candidates[clearance[candidates] >= best - TIE_M]
    spot = centres[tied[np.argmax(centres[tied, 2])]]
    return (float(spot[0]), float(spot[1]), float(spot[2]))


def default_position(console: ConsoleRuntime) -> tuple[float, float, float]:
    """The free spot in the console's appliance among the newest version of each part."""
    return free_spot(console.appliance.panels, placed_parts(console))
