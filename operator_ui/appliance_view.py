"""The appliance in the scene: solid housing panels cut away on the viewer's side, every edge
outlined, and the components, each labelled with its name and description. Each console
highlights the component it has selected with its own copy of that mesh (`highlight`)."""

from __future__ import annotations

import re
import threading
from collections.abc import Sequence

import numpy as np
import trimesh
import viser
from numpy.typing import NDArray

from mapping.frames import transform_sim_to_vis
from sim.appliance import Appliance, Component
from sim.transforms import wxyz_position_from_se3

HOUSING_RGB = (170, 172, 178)
HOUSING_EDGE_RGB = (60, 62, 70)
OUTLINE_PANEL_AREA_M2 = 0.02  # outer panels with a larger face can be cut away
CUTAWAY_MIN_COSINE = 0.2
"""An outer panel is left open when its outward normal points this much towards the camera."""
COMPONENT_RGB = (150, 140, 125)  # neutral: never one of the ghosts' hues
SELECTED_COMPONENT_RGB = (240, 232, 214)
PREVIEW_RGB = {True: (236, 239, 241), False: (120, 30, 30)}  # fits / overlaps
FRAME_AXES_M = 0.12


def box_edges(size: Sequence[float], vis_T_box: NDArray[np.float64]) -> NDArray[np.float64]:
    """The 12 edges (12, 2, 3) in the vis frame of a box of full `size` (m) posed by vis_T_box."""
    half = np.asarray(size, dtype=np.float64) / 2.0
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    corners = signs * half @ vis_T_box[:3, :3].T + vis_T_box[:3, 3]
    pairs = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if np.count_nonzero(signs[a] != signs[b]) == 1]  # fmt: skip
    return np.array([[corners[a], corners[b]] for a, b in pairs])


def cutaway_panels(appliance: Appliance, toward_camera_appliance: NDArray[np.float64]) -> set[str]:
    """Names of the large outer panels whose outward normal points towards the camera
    (`toward_camera_appliance` (3,), appliance frame): left open so the operator sees in."""
    direction = np.asarray(toward_camera_appliance, dtype=np.float64)
    direction = direction / np.linalg.norm(direction)
    centres = np.array([p.appliance_T_panel[:3, 3] for p in appliance.panels])
    low, high = centres.min(axis=0), centres.max(axis=0)
    middle = (low + high) / 2
    open_side = set()
    for panel, centre in zip(appliance.panels, centres, strict=True):
        if float(np.prod(sorted(panel.size)[1:])) <= OUTLINE_PANEL_AREA_M2:
            continue
        thin = int(np.argmin(panel.size))
        normal = panel.appliance_T_panel[:3, thin]
        outer = np.isclose(centre @ normal, low @ normal, atol=1e-3) or np.isclose(
            centre @ normal, high @ normal, atol=1e-3
        )
        outward = normal if (centre - middle) @ normal > 0 else -normal
        if outer and float(outward @ direction) > CUTAWAY_MIN_COSINE:
            open_side.add(panel.name)
    return open_side


SHORT_NAME_CHARS = 22
"""A part label's short name is cut to this many characters (at a word)."""
_CLAUSE_END = re.compile(r"[;,(]| in | on | with | under | behind | at | near ")


def part_label(name: str, description: str) -> str:
    """The label beside a part in the scene: a shipped part's letter and a short name from the
    first words of its description ("A · HV capacitor block"); a part with a name of its own
    (an upload's given name) is labelled by that name alone. The full description is in the
    panel."""
    if len(name) > 2 or not description.strip():
        return name
    short = _CLAUSE_END.split(description.strip(), maxsplit=1)[0].strip()
    if len(short) > SHORT_NAME_CHARS:
        short = short[:SHORT_NAME_CHARS].rsplit(" ", 1)[0].rstrip() + "…"
    return f"{name} · {short}"


class ApplianceView:
    """/appliance/housing/<panel> (solid, but the cut-away), /appliance/housing/outline (every
    large panel's edges), /appliance/components/<name> and /appliance/labels/<name>."""

    def __init__(
        self,
        server: viser.ViserServer,
        appliance: Appliance,
        t_map: NDArray[np.float64],
        toward_camera_appliance: NDArray[np.float64],
    ) -> None:
        self._server = server
        self._t_map = t_map
        self.components: dict[str, Component] = {}
        self._meshes: dict[str, viser.MeshHandle] = {}
        self._labels: dict[str, viser.LabelHandle] = {}
        self._centres: dict[str, NDArray[np.float64]] = {}  # mesh bounds centre, object frame
        self._preview: list[viser.SceneNodeHandle] = []
        self._preview_lock = threading.Lock()  # previews come from HTTP worker threads
        self._appliance = appliance
        self._mesh_data: dict[str, trimesh.Trimesh] = {}
        self.open_panels = cutaway_panels(appliance, toward_camera_appliance)
        self._add_housing(appliance)

    def move(self, t_map: NDArray[np.float64]) -> None:
        """Draw the housing, the parts and their labels again at a new appliance pose (a
        registration): the nodes keep their names, so each is replaced in place."""
        self._t_map = np.asarray(t_map, dtype=np.float64)
        self._add_housing(self._appliance)
        for name, component in list(self.components.items()):
            self.add_component(component, self._mesh_data[name])

    def vis_T(self, appliance_T_body: NDArray[np.float64]) -> NDArray[np.float64]:
        return transform_sim_to_vis(self._t_map, appliance_T_body)

    def _add_housing(self, appliance: Appliance) -> None:
        edges = []
        with self._server.atomic():
            for panel in appliance.panels:
                vis_T_panel = self.vis_T(panel.appliance_T_panel)
                if float(np.prod(sorted(panel.size)[1:])) > OUTLINE_PANEL_AREA_M2:
                    edges.append(box_edges(panel.size, vis_T_panel))
                if panel.name in self.open_panels:
                    continue
                wxyz, position = wxyz_position_from_se3(vis_T_panel)
                self._server.scene.add_box(
                    f"/appliance/housing/{panel.name}",
                    color=HOUSING_RGB,
                    dimensions=panel.size,
                    cast_shadow=False,
                    receive_shadow=False,
                    wxyz=wxyz,
                    position=position,
                )
            if edges:
                self._server.scene.add_line_segments(
                    "/appliance/housing/outline",
                    np.concatenate(edges).astype(np.float32),
                    colors=HOUSING_EDGE_RGB,
                    thickness=1.5,
                    thickness_units="screen",
                )

    @property
    def labels(self) -> dict[str, viser.LabelHandle]:
        """The parts' labels, by component name."""
        return dict(self._labels)

    def show_labels(self, visible: bool) -> None:
        """Show or hide every part's label (hidden while a target is locked: the target's
        ghost label is the one the operator needs, and a part's label could cover it)."""
        for label in self._labels.values():
            if label.visible != visible:
                label.visible = visible

    def add_component(self, component: Component, mesh: trimesh.Trimesh) -> None:
        """Draw (or replace) a component's mesh (object frame, m) and its label."""
        self._mesh_data[component.name] = mesh
        wxyz, position = wxyz_position_from_se3(self.vis_T(component.appliance_T_object))
        top = np.asarray(mesh.bounds[1], dtype=np.float64)
        label_at = self.vis_T(component.appliance_T_object) @ np.array([0.0, 0.0, top[2], 1.0])
        with self._server.atomic():
            self._meshes[component.name] = self._server.scene.add_mesh_simple(
                f"/appliance/components/{component.name}",
                np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32),
                color=COMPONENT_RGB,
                cast_shadow=False,
                receive_shadow=False,
                wxyz=wxyz,
                position=position,
            )
            self._labels[component.name] = self._server.scene.add_label(
                f"/appliance/labels/{component.name}",
                part_label(component.name, component.description),
                position=tuple(label_at[:3]),
                font_screen_scale=0.8,
                anchor="bottom-center",
            )
        self.components[component.name] = component
        self._centres[component.name] = np.asarray(mesh.bounds, dtype=np.float64).mean(axis=0)

    def highlight(self, scene: viser.SceneApi, name: str) -> viser.MeshHandle | None:
        """Component `name` in the selected colour in `scene` (one console's own scene: the
        copy shadows the shared mesh there only; remove it to unhighlight). None if unknown."""
        shared = self._meshes.get(name)
        if shared is None:
            return None
        return scene.add_mesh_simple(
            shared.name,
            shared.vertices,
            shared.faces,
            color=SELECTED_COMPONENT_RGB,
            cast_shadow=False,
            receive_shadow=False,
            wxyz=shared.wxyz,
            position=shared.position,
        )

    def show_preview(
        self, text: str, mesh: trimesh.Trimesh, appliance_T_object: NDArray, fits: bool
    ) -> None:
        """An upload's part at its entered pose (/upload/preview, dark red when it overlaps),
        labelled `text`, with the appliance frame's axes at its origin (/upload/frame)."""
        vis_T_object = self.vis_T(appliance_T_object)
        wxyz, position = wxyz_position_from_se3(vis_T_object)
        frame_wxyz, frame_position = wxyz_position_from_se3(self.vis_T(np.eye(4)))
        top = vis_T_object @ np.array([0.0, 0.0, float(mesh.bounds[1][2]), 1.0])
        scene = self._server.scene
        with self._preview_lock, self._server.atomic():
            self._clear_preview()
            mesh_handle = scene.add_mesh_simple(
                "/upload/preview",
                np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32),
                color=PREVIEW_RGB[fits],
                cast_shadow=False,
                receive_shadow=False,
                wxyz=wxyz,
                position=position,
            )
            label = scene.add_label("/upload/preview_label", text, position=tuple(top[:3]))
            frame = scene.add_frame(
                "/upload/frame",
                wxyz=frame_wxyz,
                position=frame_position,
                axes_length=FRAME_AXES_M,
                axes_radius=FRAME_AXES_M / 40,
            )
            frame_label = scene.add_label(
                "/upload/frame_label",
                "appliance frame (x red, y green, z blue)",
                position=frame_position,
            )
            self._preview = [mesh_handle, label, frame, frame_label]

    def clear_preview(self) -> None:
        """Remove an upload's preview (when its part is submitted, or replaced by another)."""
        with self._preview_lock:
            self._clear_preview()

    def _clear_preview(self) -> None:
        for handle in self._preview:
            handle.remove()
        self._preview = []

    def focus_point(self, name: str) -> NDArray[np.float64]:
        """The centre (3,) of component `name`'s mesh bounds in the vis frame (m)."""
        vis_T_object = self.vis_T(self.components[name].appliance_T_object)
        return vis_T_object[:3, :3] @ self._centres[name] + vis_T_object[:3, 3]
