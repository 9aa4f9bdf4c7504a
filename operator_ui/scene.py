"""The operator console's viser scene: appliance, live robot, target lock and shared panels,
and one `ComponentPanel` (component choice, camera presets, Ghosts panel, ghosts) per console.

Shared by every console (one robot, one lock): the appliance and its parts, the live robot, the
locked target's approach and the Target and trials panels. Each connected viser client gets its
own `ComponentPanel` on connect, freed on disconnect. UI code does no I/O: user actions (ghost
click, component choice) go to callbacks given by the server, which decides and calls back into
the scene (`set_locked`, a panel's `show_ats`, ...).
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping, Sequence

import numpy as np
import trimesh
import viser
from numpy.typing import NDArray

from mapping.frames import transform_sim_to_vis
from operator_ui.alignment import Alignment
from operator_ui.alignment_gauges import AlignmentGauges
from operator_ui.appliance_view import ApplianceView
from operator_ui.approach_view import ApproachView
from operator_ui.camera_presets import HAND_FOLLOW_LABEL, OPERATOR_OFFSET, CameraView, bay_views
from operator_ui.cell import CellLayout
from operator_ui.component_panel import ComponentPanel, PanelFolders
from operator_ui.errors import OperatorUiError
from operator_ui.ghosts import GhostsHost
from operator_ui.guidance import GuidanceReadout, format_guidance
from operator_ui.hand_follow import HandFollow
from operator_ui.hand_geometry import HandGeometry
from operator_ui.robot_view import RobotView
from operator_ui.trial_chart import rates_chart
from operator_ui.urdf_model import UrdfModel
from sim.affordance_template import QUALITY_LEVELS
from sim.appliance import Appliance, Component
from sim.transforms import se3

logger = logging.getLogger(__name__)

__all__ = ["ConsoleScene"]

SERVER_PANEL = -1
"""The key of a panel drawn on the server itself (every console sees it), not on one client."""

RENDER_NOTE_HTML = (
    '<div class="atconsole-render-note" hidden style="font-size:12px;opacity:0.8">'
    "Software WebGL (no GPU in use): the view draws in fast mode and may lag; "
    "<code>?render=full</code> on the URL draws at full quality.</div>"
)
"""Shown only where the page finds a software renderer (operator_ui/pages/render_quality.js),
in place of viser's notification over the safety controls."""

PanelCallback = Callable[[ComponentPanel], None]


class ConsoleScene:
    """The 3D scene and side panel of the consoles of a running `viser.ViserServer`.

    Per console (`ComponentPanel`): `on_ghost_click(panel, at_key)` fires when its operator
    clicks one of its ghosts; `on_component_select(panel, name)` when they pick a component in
    its dropdown; `on_console_open(panel)` when a console connects (the server then draws its
    component into it). Shared: `on_trial(success, note)` when an extraction attempt is
    recorded. `component_meshes` (name -> mesh in the object frame, m) defaults to loading
    each component's `mesh_path` once, here.
    """

    def __init__(
        self,
        server: viser.ViserServer,
        appliance: Appliance,
        cell: CellLayout,
        on_ghost_click: Callable[[ComponentPanel, str], None],
        on_component_select: Callable[[ComponentPanel, str], None] | None = None,
        component_meshes: Mapping[str, trimesh.Trimesh] | None = None,
        on_trial: Callable[[bool, str], None] | None = None,
        on_console_open: PanelCallback | None = None,
    ) -> None:
        self.server = server
        self.appliance = appliance
        self.cell = cell
        self.t_map = cell.t_map
        self._on_ghost_click = on_ghost_click
        self._on_component_select = on_component_select
        self._on_console_open = on_console_open
        self._on_trial = on_trial
        self._lock = threading.RLock()
        self._panels: dict[int, ComponentPanel] = {}
        self._panels_lock = threading.Lock()  # never held while calling out
        self.locked: str | None = None
        """The key of the locked AT drawn for every console (None: no lock drawn)."""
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
        self.approach = ApproachView(server)
        self.robot = RobotView(
            server,
            UrdfModel.from_file(cell.arm_urdf_path),
            hand,
            cell.vis_T_base,
            tool0_T_palm=cell.tool0_T_palm,
        )
        self.hand_follow = HandFollow(server, self.robot.arm_handles)
        self._locked_vis_T_palm: NDArray[np.float64] | None = None
        self._build_gui()
        self.update_robot(cell.home_arm_positions, (0,) * 7)
        server.on_client_connect(self.open_panel)
        server.on_client_disconnect(self._client_disconnected)

    # --- scene ------------------------------------------------------------------------------
    def _bay_centre(self) -> NDArray[np.float64]:
        panels = [p.appliance_T_panel[:3, 3] for p in self.appliance.panels]
        center_appliance = np.mean(panels, axis=0) if panels else np.zeros(3)
        return transform_sim_to_vis(self.t_map, se3(None, center_appliance))[:3, 3]

    def move_appliance(self, t_map: NDArray[np.float64]) -> None:
        """The appliance has a new pose in the vis world (a registration): draw it there and
        move the camera presets with it. The ghosts follow when their sets are drawn again."""
        with self._lock:
            self.t_map = np.asarray(t_map, dtype=np.float64)
            self.appliance_view.move(self.t_map)
            self.views.update(bay_views(self._bay_centre()))  # the panels hold this mapping
            self._set_initial_camera(self.views["Operator view"])
            names = tuple(self._components)
            for panel in self.panels():
                panel.set_options(names)  # redraws each console's highlight

    def _set_initial_camera(self, view: CameraView) -> None:
        """Start every client's camera in the operator view, looking into the appliance."""
        self.server.initial_camera.look_at = view.look_at
        self.server.initial_camera.position = view.position
        self.server.initial_camera.up = (0.0, 0.0, 1.0)

    @property
    def _components(self) -> dict[str, Component]:
        return self.appliance_view.components

    def add_component(self, component: Component, mesh: trimesh.Trimesh) -> None:
        """Draw (or replace) a component's mesh (object frame, m) and offer it in every
        console's dropdown."""
        with self._lock:
            self.appliance_view.add_component(component, mesh)
            names = tuple(self._components)
            for panel in self.panels():
                panel.set_options(names)

    def vis_T_object(self, component_name: str) -> NDArray[np.float64]:
        """Pose (4x4) of a component's object frame in the vis world."""
        if component_name not in self._components:
            raise OperatorUiError(
                f"no component {component_name!r} in the scene (known: {list(self._components)})"
            )
        return self.appliance_view.vis_T(self._components[component_name].appliance_T_object)

    # --- consoles ---------------------------------------------------------------------------
    def open_panel(self, host: GhostsHost) -> ComponentPanel:
        """A console's own panel and ghosts on `host` (a client as it connects; the server for a
        console-less panel), handed to `on_console_open` to be drawn into."""
        panel = ComponentPanel(
            host, self._folders, self.appliance_view, self.views, self.hand,
            on_ghost_click=lambda p, key: self._on_ghost_click(p, key),
            on_component_select=self._on_component_select,
        )  # fmt: skip
        key = SERVER_PANEL if panel.client_id is None else panel.client_id
        with self._panels_lock:
            replaced = self._panels.get(key)
            self._panels[key] = panel
        if replaced is not None:
            replaced.close(remove_elements=True)
        if panel.client_id is not None and panel.client_id not in self.server.get_clients():
            self._free(key)  # it disconnected while its panel was being built
            panel.drawn.set()
            return panel
        logger.debug("console %s opened (%d open)", key, len(self._panels))
        try:
            if self._on_console_open is not None:
                self._on_console_open(panel)
        finally:
            panel.drawn.set()
        return panel

    def close_panel(self, panel: ComponentPanel) -> None:
        """Remove a console-less panel (`open_panel(server)`) and its elements."""
        self._free(SERVER_PANEL if panel.client_id is None else panel.client_id, remove=True)

    def _client_disconnected(self, client: viser.ClientHandle) -> None:
        self.hand_follow.stop(client.client_id)
        self._free(client.client_id)

    def _follow_hand(self, client: viser.ClientHandle | None) -> None:
        if client is not None and self.hand_follow.start(client) is None:
            client.add_notification("atconsole", "No live hand pose yet.", auto_close_seconds=4.0)

    def _free(self, key: int, remove: bool = False) -> None:
        with self._panels_lock:
            panel = self._panels.pop(key, None)
        if panel is not None:
            panel.close(remove_elements=remove)
            logger.debug("console %s closed (%d open)", key, len(self._panels))

    def panels(self) -> list[ComponentPanel]:
        """The open consoles' panels (a snapshot), without those of clients that have just
        disconnected (viser drops the client before its disconnect callback frees the panel)."""
        connected = self.server.get_clients()
        with self._panels_lock:
            panels = list(self._panels.values())
        return [p for p in panels if p.client_id is None or p.client_id in connected]

    def panel(self, client_id: int) -> ComponentPanel | None:
        """The panel of the connected client `client_id` (None: not connected, or freed)."""
        with self._panels_lock:
            return self._panels.get(client_id)

    # --- shared GUI ---------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        # Every console's own elements (ComponentPanel) go into these shared folders.
        component, view = gui.add_folder("Component"), gui.add_folder("View")
        with gui.add_folder("Alignment"):  # high in the panel: read while moving
            self.gauges = AlignmentGauges(self.server)
        self._folders = PanelFolders(
            component=component, view=view, ghosts=gui.add_folder("Ghosts")
        )
        with self._folders.view:
            # Shared (every console has it); the click makes only that console follow.
            self.hand_follow_button = gui.add_button(
                HAND_FOLLOW_LABEL, hint="Camera on the live hand and the locked target (key F)"
            )
            gui.add_html(RENDER_NOTE_HTML)
        self.hand_follow_button.on_click(lambda event: self._follow_hand(event.client))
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

    # --- the lock and the shared panels ---------------------------------------------------------
    def set_locked(
        self,
        at_key: str | None,
        vis_T_palm: NDArray[np.float64] | None = None,
        standoff_m: float = 0.0,
        component: str | None = None,
    ) -> None:
        """Show `at_key` as the locked target for every console: its approach path and
        pre-grasp pose onto `vis_T_palm` (4x4, vis) from `standoff_m` back; None clears it.
        Each console draws the locked ghost itself (`ComponentPanel.set_locked`); the parts'
        labels give way to its label (which names the `component`) until the lock is cleared."""
        with self._lock:
            self.appliance_view.show_labels(at_key is None)
            self.locked = at_key
            self._locked_vis_T_palm = None if vis_T_palm is None else np.array(vis_T_palm)
            if at_key is None or vis_T_palm is None:
                self.locked = None
                self._locked_vis_T_palm = None
                self.approach.clear()
                self.set_guidance(None)
                self.gauges.show(None)
            else:
                self.approach.show(vis_T_palm, standoff_m)

    def set_details(self, markdown: str) -> None:
        self.details_markdown.content = markdown

    def set_trial_rates(self, markdown: str, levels: Sequence[tuple[str, int, int]]) -> None:
        """The trials panel: the success-rate table (per quality level and per AT) and the bar
        chart of the `levels` (level, trials, successes)."""
        self.rates_markdown.content = markdown
        self.rates_chart.image = rates_chart(levels)

    def set_guidance(self, readout: GuidanceReadout | None) -> None:
        self.guidance_markdown.content = format_guidance(readout)

    def set_alignment(self, readout: Alignment | None) -> bool:
        """The alignment gauges (None: no target); True if they were resent."""
        return self.gauges.show(readout)

    def notify(self, text: str, title: str = "atconsole") -> None:
        """A toast in every connected browser (e.g. "new ATs for X")."""
        for client in self.server.get_clients().values():
            client.add_notification(title, text, auto_close_seconds=6.0)
        logger.info("notified %d clients: %s", len(self.server.get_clients()), text)

    # --- live robot -------------------------------------------------------------------------
    def update_robot(
        self, arm_positions: Sequence[float], hand_pulses: Sequence[int]
    ) -> NDArray[np.float64]:
        """Move the live robot (arm angles (7,) rad, hand pulses (7,)) and the cameras following
        it; returns vis_T_palm 4x4."""
        vis_T_palm = self.robot.update(arm_positions, hand_pulses)
        self.hand_follow.update(vis_T_palm, self._locked_vis_T_palm)
        return vis_T_palm
