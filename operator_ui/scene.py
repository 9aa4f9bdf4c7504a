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

from mapping.frames import se3, transform_sim_to_vis
from operator_ui.appliance_view import ApplianceView
from operator_ui.approach_view import ApproachView
from operator_ui.camera_presets import OPERATOR_OFFSET, CameraView, bay_views, focus_view
from operator_ui.cell import CellLayout
from operator_ui.errors import OperatorUiError
from operator_ui.ghost_legend import COLOR_MODE_LABELS, LEGEND, format_validation, legend_image
from operator_ui.ghosts import GhostFilter, GhostLayer
from operator_ui.guidance import GuidanceReadout, format_guidance
from operator_ui.hand_geometry import HandGeometry
from operator_ui.robot_view import RobotView
from operator_ui.trial_chart import rates_chart
from operator_ui.urdf_model import UrdfModel
from sim.affordance_template import QUALITY_LEVELS, ATSet
from sim.appliance import Appliance, Component

logger = logging.getLogger(__name__)

DEFAULT_TOP_N = 3  # the best few ghosts by default; the rest on demand


def _move_camera(event: viser.GuiEvent, view: CameraView) -> None:
    """Move the camera of the console whose button was pressed (only that one)."""
    if event.client is not None:
        with event.client.atomic():
            event.client.camera.position = view.position
            event.client.camera.look_at = view.look_at
            event.client.camera.up_direction = (0.0, 0.0, 1.0)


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
        self._at_set: ATSet | None = None
        self.hand = hand = HandGeometry(cell.hand_urdf_path)
        server.scene.set_up_direction("+z")
        # No shadow maps and no image-based lighting: under software WebGL each was a large share
        # of every frame (with the environment map 1-10 frames/s in headless Chromium at
        # 1600x1000, without it 11-40, measured in the same run). A hemisphere light gives the
        # faces turned away from the default lights their shading instead.
        server.scene.configure_default_lights(cast_shadow=False)
        server.scene.configure_environment_map(hdri=None)
        server.scene.add_light_hemisphere(
            "/lights/hemisphere", sky_color=(255, 255, 255), ground_color=(120, 120, 120),
            intensity=2.0,
        )  # fmt: skip
        self.views = bay_views(self._bay_centre())
        self._set_initial_camera(self.views["Operator view"])
        toward_camera = np.linalg.inv(self.t_map[:3, :3]) @ OPERATOR_OFFSET  # appliance frame
        self.appliance_view = ApplianceView(server, appliance, self.t_map, toward_camera)
        if component_meshes is None:
            from sim.component_mesh import load_component_mesh

            component_meshes = {
                c.name: load_component_mesh(c.mesh_path) for c in appliance.components
            }
        for component in appliance.components:
            self.add_component(component, component_meshes[component.name])
        self.ghosts = GhostLayer(server, hand, on_ghost_click, root="/ats")
        self.approach = ApproachView(server)
        self.robot = RobotView(
            server,
            UrdfModel.from_file(cell.arm_urdf_path),
            hand,
            cell.vis_T_base,
            tool0_T_palm=cell.tool0_T_palm,
        )
        self._build_gui()
        self.update_robot(cell.home_arm_positions, (0,) * 7)

    # --- scene ------------------------------------------------------------------------------
    def _bay_centre(self) -> NDArray[np.float64]:
        panels = [p.appliance_T_panel[:3, 3] for p in self.appliance.panels]
        center_appliance = np.mean(panels, axis=0) if panels else np.zeros(3)
        return transform_sim_to_vis(self.t_map, se3(None, center_appliance))[:3, 3]

    def _set_initial_camera(self, view: CameraView) -> None:
        """Start every client's camera in the operator view, looking into the appliance."""
        self.server.initial_camera.look_at = view.look_at
        self.server.initial_camera.position = view.position
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    @property
    def _components(self) -> dict[str, Component]:
        return self.appliance_view.components

    def add_component(self, component: Component, mesh: trimesh.Trimesh) -> None:
        """Draw (or replace) a component's mesh (object frame, m) and offer it in the dropdown."""
        with self._lock:
            self.appliance_view.add_component(component, mesh)
            if hasattr(self, "component_dropdown"):
                self.component_dropdown.options = tuple(self._components)

    def vis_T_object(self, component_name: str) -> NDArray[np.float64]:
        """Pose (4x4) of a component's object frame in the vis world."""
        if component_name not in self._components:
            raise OperatorUiError(
                f"no component {component_name!r} in the scene (known: {list(self._components)})"
            )
        return self.appliance_view.vis_T(self._components[component_name].appliance_T_object)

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
            self.component_markdown = gui.add_markdown(self._describe(names[0]))
        with gui.add_folder("View"):
            view_buttons = {label: gui.add_button(label) for label in self.views}
            self.focus_button = gui.add_button("Focus on the selected part")
        with gui.add_folder("Ghosts"):
            gui.add_markdown(LEGEND)
            self.validation_markdown = gui.add_markdown(format_validation(None))
            gui.add_image(legend_image(), label="best (red) → worst (blue)", format="png")
            self.quality_checkboxes = {q: gui.add_checkbox(q, True) for q in QUALITY_LEVELS}
            self.top_n_slider = gui.add_slider(
                "Top N", min=1, max=20, step=1, initial_value=DEFAULT_TOP_N
            )
            self.previous_button = gui.add_button("Previous AT")
            self.next_button = gui.add_button("Next AT")
            self.show_ghosts_checkbox = gui.add_checkbox("Show ghosts", True)
            self.others_checkbox = gui.add_checkbox("Show the others while locked", False)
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
            self.rates_chart = gui.add_image(
                rates_chart([(q, 0, 0) for q in QUALITY_LEVELS]), label="success rate", format="png"
            )
            self.rates_markdown = gui.add_markdown("No trials recorded yet.")

        def record(success: bool) -> None:
            if self._on_trial is not None:
                self._on_trial(success, self.trial_note.value)
                self.trial_note.value = ""

        self.success_button.on_click(lambda _: record(True))
        self.failure_button.on_click(lambda _: record(False))
        for label, button in view_buttons.items():
            button.on_click(lambda event, view=self.views[label]: _move_camera(event, view))
        self.focus_button.on_click(lambda event: _move_camera(event, self.focus_view()))
        self.next_button.on_click(lambda _: self._step(+1))
        self.previous_button.on_click(lambda _: self._step(-1))

        @self.component_dropdown.on_update
        def _(_: viser.GuiEvent) -> None:
            if not self._quiet and self._on_component_select is not None:
                self._on_component_select(self.component_dropdown.value)

        for handle in (*self.quality_checkboxes.values(), self.top_n_slider):
            handle.on_update(self._filters_changed)
        self.show_ghosts_checkbox.on_update(self._filters_changed)
        self.others_checkbox.on_update(self._filters_changed)
        self.color_mode_dropdown.on_update(self._filters_changed)

    def _describe(self, name: str) -> str:
        component = self._components.get(name)
        if component is None:
            return "No component."
        return f"**{name}**: {component.description or 'no description'}"

    def focus_view(self) -> CameraView:
        """The camera preset close on the selected component."""
        name = self.component_dropdown.value
        if name not in self._components:
            return self.views["Operator view"]
        return focus_view(self.appliance_view.focus_point(name))

    def _step(self, offset: int) -> None:
        """Lock the AT `offset` places from the locked one in rank order (as a click would)."""
        at_id = self.ghosts.step(offset)
        if at_id is not None:
            self.ghosts.on_click(at_id)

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
                    others_when_locked=bool(self.others_checkbox.value),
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
            self.component_markdown.content = self._describe(name)
            self.appliance_view.select(name)

    # --- ATs, lock, panels ------------------------------------------------------------------
    def show_ats(self, component_name: str, at_set: ATSet | None, note: str = "") -> None:
        """Draw the ATs of `component_name` as ghosts (replacing any others); None clears them.
        `note` (markdown) goes under the set's validation verdict."""
        with self._lock:
            if at_set is not None and at_set.component != component_name:
                raise OperatorUiError(
                    f"AT set is for component {at_set.component!r}, not {component_name!r}"
                )
            vis_T_object = self.vis_T_object(component_name)
            self.select_component(component_name)
            self._at_set = at_set
            self.validation_markdown.content = format_validation(at_set, note)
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
        """Show `at_id` as the locked target (drawn alone unless the others are asked for,
        with its approach path and pre-grasp pose), or none."""
        with self._lock:
            self.ghosts.set_locked(at_id)
            if at_id is None:
                self.approach.clear()
                self.set_guidance(None)
            else:
                standoff = self.ghosts.template(at_id).approach.standoff_m  # type: ignore[union-attr]
                self.approach.show(self.vis_T_palm_of(at_id), standoff)

    def set_details(self, markdown: str) -> None:
        self.details_markdown.content = markdown

    def set_trial_rates(self, markdown: str, levels: Sequence[tuple[str, int, int]]) -> None:
        """The trials panel: the success-rate table (per quality level and per AT) and the bar
        chart of the `levels` (level, trials, successes)."""
        self.rates_markdown.content = markdown
        self.rates_chart.image = rates_chart(levels)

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
