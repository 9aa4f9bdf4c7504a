"""The operator console's viser scene: appliance, AT ghosts, live robot, target lock and panels.

UI code does no I/O: user actions (ghost click, component choice) go to callbacks given by the
server, which decides and calls back into the scene (`set_locked`, `show_ats`, ...).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import trimesh
import viser
from numpy.typing import NDArray

from mapping.frames import se3, transform_sim_to_vis, wxyz_position_from_se3
from operator_ui.cell import CellLayout
from operator_ui.errors import OperatorUiError
from operator_ui.ghosts import GhostFilter, GhostLayer
from operator_ui.guidance import GuidanceReadout, format_guidance
from operator_ui.hand_geometry import HandGeometry
from operator_ui.robot_view import RobotView
from operator_ui.urdf_model import UrdfModel
from sim.affordance_template import QUALITY_LEVELS, ATSet
from sim.appliance import Appliance, Component
from sim.at_selection import d_h_color

logger = logging.getLogger(__name__)

HOUSING_RGB = (150, 152, 158)
HOUSING_EDGE_RGB = (85, 88, 96)
OUTLINE_PANEL_AREA_M2 = 0.02  # panels with a larger face are drawn as outlines
CAMERA_OFFSET = np.array([-0.2, -0.6, 0.5])  # m, from the appliance centre towards the robot
COMPONENT_RGB = (214, 170, 90)
LEGEND = (
    "**Ghost colour = normalised d_h** (distance of the hand's centre to the object's COM):  \n"
    "red = small d_h = best … blue = large d_h = worst; or, colouring by **robustness** (the "
    "simulated hold and extraction), red = 1 … blue = 0. Top N follows the ranking: grasps that "
    "extracted the part in simulation first. Click one to lock it."
)
COLOR_MODE_LABELS = {"d_h (paper)": "d_h", "robustness (simulated)": "robustness"}


def format_validation(at_set: ATSet | None) -> str:
    """The set's simulated validation in one block: how many ATs extract, and its verdict."""
    if at_set is None:
        return "No AT set for this component yet."
    count = len(at_set.templates)
    extracting = sum(t.validation.extracted for t in at_set.templates)
    return (
        f"**Validation:** {extracting} of {count} ATs extract the part in simulation.  \n"
        f"{at_set.stats.validation.verdict}"
    )


def box_edges(size: Sequence[float], vis_T_box: NDArray[np.float64]) -> NDArray[np.float64]:
    """The 12 edges (12, 2, 3) in the vis frame of a box of full `size` (m) posed by vis_T_box."""
    half = np.asarray(size, dtype=np.float64) / 2.0
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    corners = signs * half @ vis_T_box[:3, :3].T + vis_T_box[:3, 3]
    pairs = [(a, b) for a in range(8) for b in range(a + 1, 8)
             if np.count_nonzero(signs[a] != signs[b]) == 1]  # fmt: skip
    return np.array([[corners[a], corners[b]] for a, b in pairs])


def legend_image(width: int = 256, height: int = 14) -> NDArray[np.uint8]:
    """RGB image (height, width, 3) uint8 of the d_h colour scale, best (0) on the left."""
    row = np.array([d_h_color(t) for t in np.linspace(0.0, 1.0, width)]) * 255.0
    return np.rint(np.broadcast_to(row, (height, width, 3))).astype(np.uint8)


class ConsoleScene:
    """The 3D scene and side panel of one console, on a running `viser.ViserServer`.

    `on_ghost_click(at_id)` fires when the operator clicks a ghost; `on_component_select(name)`
    when they pick a component in the dropdown; `on_trial(success, note)` when they record an
    extraction attempt. `component_meshes` (name -> mesh in the object
    frame, m) defaults to loading each component's `mesh_path` once, here.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        appliance: Appliance,
        cell: CellLayout,
        on_ghost_click: Callable[[str], None],
        on_component_select: Callable[[str], None] | None = None,
        component_meshes: Mapping[str, trimesh.Trimesh] | None = None,
        on_trial: Callable[[bool, str], None] | None = None,
    ) -> None:
        self.server = server
        self.appliance = appliance
        self.cell = cell
        self.t_map = cell.t_map
        self._on_component_select = on_component_select
        self._on_trial = on_trial
        self._lock = threading.RLock()
        self._quiet = False
        self._components: dict[str, Component] = {}
        self._at_set: ATSet | None = None
        hand = HandGeometry(cell.hand_urdf_path)
        server.scene.set_up_direction("+z")
        # No shadow maps: under software WebGL they were a large share of every frame.
        server.scene.configure_default_lights(cast_shadow=False)
        self._point_camera_at_the_bay()
        self._add_housing()
        if component_meshes is None:
            from sim.component_mesh import load_component_mesh

            component_meshes = {
                c.name: load_component_mesh(c.mesh_path) for c in appliance.components
            }
        for component in appliance.components:
            self.add_component(component, component_meshes[component.name])
        self.ghosts = GhostLayer(server, hand, on_ghost_click, root="/ats")
        self.robot = RobotView(
            server, UrdfModel.from_file(cell.arm_urdf_path), hand, cell.vis_T_base
        )
        self._build_gui()
        self.update_robot(cell.home_arm_positions, (0,) * 7)

    # --- scene ------------------------------------------------------------------------------
    def _vis_pose(self, appliance_T_body: NDArray[np.float64]):
        return wxyz_position_from_se3(transform_sim_to_vis(self.t_map, appliance_T_body))

    def _point_camera_at_the_bay(self) -> None:
        """Start every client's camera above the operator's side, looking into the appliance."""
        panels = [p.appliance_T_panel[:3, 3] for p in self.appliance.panels]
        center_appliance = np.mean(panels, axis=0) if panels else np.zeros(3)
        look_at = transform_sim_to_vis(self.t_map, se3(None, center_appliance))[:3, 3]
        self.server.initial_camera.look_at = tuple(look_at)
        self.server.initial_camera.position = tuple(look_at + CAMERA_OFFSET)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    def _add_housing(self) -> None:
        """Large sheet-metal panels as outlines (a cutaway: the operator sees into the housing,
        and big translucent faces cost the browser about 1 s per update under software WebGL);
        brackets, clips and posts as solid boxes."""
        edges = []
        with self.server.atomic():
            for panel in self.appliance.panels:
                vis_T_panel = transform_sim_to_vis(self.t_map, panel.appliance_T_panel)
                face_area = float(np.prod(sorted(panel.size)[1:]))
                if face_area > OUTLINE_PANEL_AREA_M2:
                    edges.append(box_edges(panel.size, vis_T_panel))
                    continue
                wxyz, position = wxyz_position_from_se3(vis_T_panel)
                self.server.scene.add_box(
                    f"/appliance/housing/{panel.name}",
                    color=HOUSING_RGB,
                    dimensions=panel.size,
                    cast_shadow=False,
                    receive_shadow=False,
                    wxyz=wxyz,
                    position=position,
                )
            if edges:
                self.server.scene.add_line_segments(
                    "/appliance/housing/outline",
                    np.concatenate(edges).astype(np.float32),
                    colors=HOUSING_EDGE_RGB,
                    thickness=1.5,
                    thickness_units="screen",
                )

    def add_component(self, component: Component, mesh: trimesh.Trimesh) -> None:
        """Draw (or replace) a component's mesh (object frame, m) and offer it in the dropdown."""
        with self._lock:
            wxyz, position = self._vis_pose(component.appliance_T_object)
            self.server.scene.add_mesh_simple(
                f"/appliance/components/{component.name}",
                np.asarray(mesh.vertices, dtype=np.float32),
                np.asarray(mesh.faces, dtype=np.uint32),
                color=COMPONENT_RGB,
                cast_shadow=False,
                receive_shadow=False,
                wxyz=wxyz,
                position=position,
            )
            self._components[component.name] = component
            if hasattr(self, "component_dropdown"):
                self.component_dropdown.options = tuple(self._components)

    def vis_T_object(self, component_name: str) -> NDArray[np.float64]:
        """Pose (4x4) of a component's object frame in the vis world."""
        if component_name not in self._components:
            raise OperatorUiError(
                f"no component {component_name!r} in the scene (known: {list(self._components)})"
            )
        return transform_sim_to_vis(self.t_map, self._components[component_name].appliance_T_object)

    def vis_T_palm_of(self, at_id: str) -> NDArray[np.float64]:
        """Target palm pose (4x4, vis world) of an AT among the shown component's ghosts."""
        template = self.ghosts.template(at_id)
        if template is None or self.ghosts.component is None:
            raise OperatorUiError(f"no AT {at_id!r} among the ghosts of {self.ghosts.component!r}")
        return self.vis_T_object(self.ghosts.component) @ template.object_T_palm

    # --- GUI --------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        names = tuple(self._components) or ("(none)",)
        with gui.add_folder("Component"):
            self.component_dropdown = gui.add_dropdown("Component", names, initial_value=names[0])
        with gui.add_folder("Ghosts"):
            gui.add_markdown(LEGEND)
            self.validation_markdown = gui.add_markdown(format_validation(None))
            gui.add_image(legend_image(), label="best (red) → worst (blue)", format="png")
            self.quality_checkboxes = {q: gui.add_checkbox(q, True) for q in QUALITY_LEVELS}
            self.top_n_slider = gui.add_slider("Top N", min=1, max=20, step=1, initial_value=20)
            self.show_ghosts_checkbox = gui.add_checkbox("Show ghosts", True)
            labels = tuple(COLOR_MODE_LABELS)
            self.color_mode_dropdown = gui.add_dropdown(
                "Colour by", labels, initial_value=labels[0]
            )
        with gui.add_folder("Target"):
            self.details_markdown = gui.add_markdown("No AT locked.")
            self.guidance_markdown = gui.add_markdown(format_guidance(None))
        with gui.add_folder("Extraction trials"):
            self.trial_note = gui.add_text("Note", initial_value="")
            self.success_button = gui.add_button("Record success")
            self.failure_button = gui.add_button("Record failure")
            self.rates_markdown = gui.add_markdown("No trials recorded yet.")

        def record(success: bool) -> None:
            if self._on_trial is not None:
                self._on_trial(success, self.trial_note.value)
                self.trial_note.value = ""

        self.success_button.on_click(lambda _: record(True))
        self.failure_button.on_click(lambda _: record(False))

        @self.component_dropdown.on_update
        def _(_: viser.GuiEvent) -> None:
            if not self._quiet and self._on_component_select is not None:
                self._on_component_select(self.component_dropdown.value)

        for handle in (*self.quality_checkboxes.values(), self.top_n_slider):
            handle.on_update(self._filters_changed)
        self.show_ghosts_checkbox.on_update(self._filters_changed)
        self.color_mode_dropdown.on_update(self._filters_changed)

    def _filters_changed(self, _: viser.GuiEvent | None = None) -> None:
        if self._quiet:
            return
        with self._lock:
            count = len(self._at_set.templates) if self._at_set else 0
            top_n = int(self.top_n_slider.value)
            self.ghosts.set_filter(
                GhostFilter(
                    qualities=frozenset(
                        q for q, box in self.quality_checkboxes.items() if box.value
                    ),
                    top_n=None if top_n >= count else top_n,
                    visible=bool(self.show_ghosts_checkbox.value),
                    color_by=COLOR_MODE_LABELS[self.color_mode_dropdown.value],
                )
            )

    def select_component(self, name: str) -> None:
        """Show `name` in the dropdown (does not call `on_component_select`)."""
        with self._lock:
            if name not in self._components:
                raise OperatorUiError(f"no component {name!r} (known: {list(self._components)})")
            self._quiet = True
            try:
                self.component_dropdown.value = name
            finally:
                self._quiet = False

    # --- ATs, lock, panels ------------------------------------------------------------------
    def show_ats(self, component_name: str, at_set: ATSet | None) -> None:
        """Draw the ATs of `component_name` as ghosts (replacing any others); None clears them."""
        with self._lock:
            if at_set is not None and at_set.component != component_name:
                raise OperatorUiError(
                    f"AT set is for component {at_set.component!r}, not {component_name!r}"
                )
            vis_T_object = self.vis_T_object(component_name)
            self.select_component(component_name)
            self._at_set = at_set
            self.validation_markdown.content = format_validation(at_set)
            count = len(at_set.templates) if at_set else 0
            self._quiet = True
            try:
                slider_at_max = self.top_n_slider.value >= self.top_n_slider.max
                self.top_n_slider.max = max(count, 1)
                if slider_at_max or self.top_n_slider.value > count:
                    self.top_n_slider.value = max(count, 1)
            finally:
                self._quiet = False
            self.ghosts.set_templates(
                component_name, vis_T_object, at_set.templates if at_set else ()
            )
            self._filters_changed()

    def set_locked(self, at_id: str | None) -> None:
        """Show `at_id` as the locked target (opaque, its colour; others dimmed), or none."""
        with self._lock:
            self.ghosts.set_locked(at_id)
            if at_id is None:
                self.set_guidance(None)

    def set_details(self, markdown: str) -> None:
        self.details_markdown.content = markdown

    def set_trial_rates(self, markdown: str) -> None:
        """The success-rate table (per quality level and per AT) of the trials panel."""
        self.rates_markdown.content = markdown

    def set_guidance(self, readout: GuidanceReadout | None) -> None:
        self.guidance_markdown.content = format_guidance(readout)

    def notify(self, text: str, title: str = "atconsole") -> None:
        """A toast in every connected browser (e.g. "new ATs for X")."""
        for client in self.server.get_clients().values():
            client.add_notification(title, text, auto_close_seconds=6.0)
        logger.info("notified %d clients: %s", len(self.server.get_clients()), text)

    # --- live robot -------------------------------------------------------------------------
    def update_robot(
        self, arm_positions: Sequence[float], hand_pulses: Sequence[int]
    ) -> NDArray[np.float64]:
        """Move the live robot (arm angles (7,) rad, hand pulses (7,)); returns vis_T_palm 4x4."""
        return self.robot.update(arm_positions, hand_pulses)
