"""Before an upload is submitted: where the part would sit (drawn in every console with the
appliance frame's axes) and what of the housing or the other parts it would cut into."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from server.console.runtime import ConsoleRuntime
from server.jobs.report import SURFACE_SAMPLES, box_distance, surface_points
from server.storage import ComponentRecord
from server.uploads.form import ComponentUpload
from sim.appliance import Panel
from sim.component_mesh import load_component_mesh
from sim.physics_scene import BoxObstacle, MeshBody

TOUCH_M = 0.0005
"""A part closer than this (m) to a panel or another part touches or cuts into it."""


@dataclass(frozen=True)
class PlacementCheck:
    """What the part at its entered pose meets: `overlaps` (names it touches or cuts into),
    the `nearest` other thing and the gap to it (m, 0 when overlapping); None stands free."""

    overlaps: tuple[str, ...]
    nearest: str | None
    gap_m: float | None

    @property
    def fits(self) -> bool:
        return not self.overlaps

    def message(self) -> str:
        if self.overlaps:
            return f"overlaps {', '.join(self.overlaps)}: move or turn the part clear"
        if self.nearest is None:
            return "stands free (no appliance around it)"
        return f"fits: {1000 * (self.gap_m or 0.0):.0f} mm from {self.nearest}"


INSIDE_PROBES = 256  # points of the placed part tested for lying inside another part


def winding_numbers(points: NDArray[np.float64], body: MeshBody) -> NDArray[np.float64]:
    """Generalised winding number (N,) of points (N, 3) world frame about a closed mesh body:
    about 1 inside, 0 outside (the solid angles of its triangles, Van Oosterom-Strackee)."""
    corners = np.asarray(body.vertices)[np.asarray(body.faces)]  # (F, 3, 3) body frame
    corners = corners @ body.world_T_body[:3, :3].T + body.world_T_body[:3, 3]
    a, b, c = (corners[None, :, k] - points[:, None] for k in range(3))  # (N, F, 3)
    la, lb, lc = (np.linalg.norm(v, axis=2) for v in (a, b, c))
    det = np.einsum("nfk,nfk->nf", a, np.cross(b, c))
    denominator = (
        la * lb * lc
        + np.einsum("nfk,nfk->nf", a, b) * lc
        + np.einsum("nfk,nfk->nf", b, c) * la
        + np.einsum("nfk,nfk->nf", c, a) * lb
    )
    return np.arctan2(det, denominator).sum(axis=1) / (2.0 * np.pi)


def check_placement(
    target: MeshBody,
    panels: Sequence[Panel],
    parts: Sequence[tuple[str, MeshBody]],
) -> PlacementCheck:
    """Gaps (from surface samples: a few mm of sampling error) between the placed part and each
    housing panel and other part (`parts`: name, closed body), world = appliance frame; a part
    with some of it inside another counts as overlapping it."""
    points = surface_points(target, SURFACE_SAMPLES)
    gaps = {
        f"panel {p.name}": box_distance(points, BoxObstacle(p.size, p.appliance_T_panel))
        for p in panels
    }
    probes = points[np.linspace(0, len(points) - 1, INSIDE_PROBES).astype(int)]
    for name, body in parts:
        distance, _ = cKDTree(surface_points(body, SURFACE_SAMPLES)).query(points, k=1)
        inside = np.any(np.abs(winding_numbers(probes, body)) > 0.5)  # within it, not near
        gaps[f"part {name}"] = 0.0 if inside else float(distance.min())
    if not gaps:
        return PlacementCheck((), None, None)
    overlaps = tuple(sorted(name for name, gap in gaps.items() if gap <= TOUCH_M))
    nearest = min(gaps, key=gaps.__getitem__)
    return PlacementCheck(overlaps, nearest, max(0.0, gaps[nearest]))


def _body(mesh: trimesh.Trimesh, appliance_T_object: NDArray[np.float64]) -> MeshBody:
    return MeshBody(np.asarray(mesh.vertices), np.asarray(mesh.faces), appliance_T_object)


def placed_parts(
    console: ConsoleRuntime, replaced: str | None = None
) -> list[tuple[str, MeshBody]]:
    """The newest version of each of the console's appliance's parts but `replaced` (an
    upload of that name replaces it): name and closed body, world = appliance frame."""
    newest: dict[str, ComponentRecord] = {}
    for record in console.store.list_components(console.appliance_id):
        if record.name != replaced and record.id > getattr(newest.get(record.name), "id", -1):
            newest[record.name] = record
    return [
        (
            name,
            _body(
                load_component_mesh(console.store.mesh_path(r), r.mesh_units), r.appliance_T_object
            ),
        )
        for name, r in sorted(newest.items())
    ]


def preview_upload(
    console: ConsoleRuntime, form: ComponentUpload, mesh_path: Path
) -> PlacementCheck:
    """Check a parsed upload's placement against the housing and the newest version of every
    other part (one of the same name is what it replaces) and draw it in the consoles."""
    mesh = load_component_mesh(mesh_path, form.units)
    pose = form.appliance_T_object()
    parts = placed_parts(console, form.name)
    check = check_placement(_body(mesh, pose), console.appliance.panels, parts)
    console.scene.appliance_view.show_preview(
        f"preview: {form.name} ({check.message()})", mesh, pose, check.fits
    )
    return check
