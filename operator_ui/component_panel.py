"""One console's component choice: its dropdown, camera presets, Ghosts panel and ghost layer.

A `ComponentPanel` lives on one viser client (`ClientHandle.gui` / `.scene`): what one operator
browses (component, top N, quality levels, colour mode, next/previous) is theirs alone. Its GUI
elements sit in the console's shared folders, so every console keeps the same panel order.
The panel does no I/O: a choice or a ghost click goes to the callbacks it was given, and the
server draws back into it (`show_ats`, `set_locked`, ...).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from operator_ui.appliance_view import ApplianceView
from operator_ui.camera_presets import CameraView, focus_view
from operator_ui.errors import OperatorUiError
from operator_ui.ghost_legend import COLOR_MODE_LABELS, format_validation, legend_image
from operator_ui.ghost_style import NOT_HOLDING_TEXT, GhostFilter, not_holding_label
from operator_ui.ghosts import GhostLayer, GhostsHost
from operator_ui.hand_geometry import HandGeometry
from operator_ui.part_labels import PartLabels
from sim.affordance_template import QUALITY_LEVELS, AffordanceTemplate, ATSet

DEFAULT_TOP_N = 3  # the best few ghosts by default; the rest on demand


@dataclass(frozen=True)
class PanelFolders:
    """The shared (server-wide) folders every console's own elements go into."""

    component: viser.GuiFolderHandle
    view: viser.GuiFolderHandle
    ghosts: viser.GuiFolderHandle


def move_camera(event: viser.GuiEvent, view: CameraView) -> None:
    """Move the camera of the console whose button was pressed (only that one)."""
    if event.client is not None:
        with event.client.atomic():
            event.client.camera.position = view.position
            event.client.camera.look_at = view.look_at
            event.client.camera.up_direction = (0.0, 0.0, 1.0)


class ComponentPanel:
    """The component choice and ghosts of one console (`host`: a viser client; the server
    itself only for a console-less panel, e.g. a benchmark's).

    `on_ghost_click(panel, at_key)` fires when this console's operator clicks one of its ghosts
    (or steps to the next/previous AT); `on_component_select(panel, name)` when they pick a
    component in its dropdown.
    """

    def __init__(
        self,
        host: GhostsHost,
        folders: PanelFolders,
        appliance_view: ApplianceView,
        views: Mapping[str, CameraView],
        hand: HandGeometry,
        on_ghost_click: Callable[[ComponentPanel, str], None],
        on_component_select: Callable[[ComponentPanel, str], None] | None = None,
    ) -> None:
        self.host = host
        self.client_id: int | None = getattr(host, "client_id", None)
        self._appliance_view = appliance_view
        self.views = views
        self._on_component_select = on_component_select
        self._lock = threading.RLock()
        self._quiet = False
        self._closed = False
        self._at_set: ATSet | None = None
        self.drawn = threading.Event()
        """Set once the server has drawn into the panel as its console opened."""
        self._highlight: viser.MeshHandle | None = None
        self._highlighted: str | None = None
        self.ghosts = GhostLayer(host, hand, lambda key: on_ghost_click(self, key), root="/ats")
        # A set without ATs: its caging grasps that do not hold, on request; clicks do nothing.
        self.not_holding = GhostLayer(
            host, hand, lambda _key: None, root="/not_holding", label=not_holding_label, grey=True
        )
        self._vis_T_object: NDArray[np.float64] | None = None
        # This console's copies of the parts' labels, laid out for its camera (a client only).
        self.part_labels = (
            PartLabels(
                host,
                appliance_view,
                lambda: [*self.ghosts.labels, *self.not_holding.labels],
                lambda: self._highlighted,
            )
            if isinstance(host, viser.ClientHandle)
            else None
        )
        self._build_gui(folders)

    @property
    def component(self) -> str | None:
        """The component this console shows (None before the server has drawn into it)."""
        return self.ghosts.component

    @property
    def at_set(self) -> ATSet | None:
        """The AT set drawn as this console's ghosts (None: the component has none yet)."""
        return self._at_set

    @property
    def closed(self) -> bool:
        return self._closed

    # --- GUI --------------------------------------------------------------------------------
    def _build_gui(self, folders: PanelFolders) -> None:
        gui = self.host.gui
        names = tuple(self._appliance_view.components) or ("(none)",)
        with folders.component:
            self.component_dropdown = gui.add_dropdown("Component", names, initial_value=names[0])
            self.component_markdown = gui.add_markdown("No component.")
        with folders.view:
            view_buttons = {label: gui.add_button(label) for label in self.views}
            self.focus_button = gui.add_button("Focus on the selected part")
        with folders.ghosts:
            self.validation_markdown = gui.add_markdown(format_validation(None))
            image = gui.add_image(legend_image(), label="best (red) → worst (blue)", format="png")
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
            self.not_holding_checkbox = gui.add_checkbox(
                "Show caging grasps that do not hold",
                False,
                disabled=True,
                hint="A part no grasp holds: its best caging grasps, grey, labelled "
                f"'{NOT_HOLDING_TEXT}'; never targets",
            )
        self._handles: list[Any] = [
            self.component_dropdown, self.component_markdown, *view_buttons.values(),
            self.focus_button, self.validation_markdown, image,
            *self.quality_checkboxes.values(), self.top_n_slider, self.previous_button,
            self.next_button, self.show_ghosts_checkbox, self.others_checkbox,
            self.color_mode_dropdown, self.not_holding_checkbox,
        ]  # fmt: skip
        for label, button in view_buttons.items():
            # Looked up at the click: a registration moves the presets with the appliance.
            button.on_click(lambda event, label=label: move_camera(event, self.views[label]))
        self.focus_button.on_click(lambda event: move_camera(event, self.focus_view()))
        self.next_button.on_click(lambda _: self._step(+1))
        self.previous_button.on_click(lambda _: self._step(-1))

        @self.component_dropdown.on_update
        def _(_: viser.GuiEvent) -> None:
            if not self._quiet and self._on_component_select is not None:
                self._on_component_select(self, self.component_dropdown.value)

        self.not_holding_checkbox.on_update(lambda _: self._show_not_holding())
        for handle in (
            *self.quality_checkboxes.values(),
            self.top_n_slider,
            self.show_ghosts_checkbox,
            self.others_checkbox,
            self.color_mode_dropdown,
        ):
            handle.on_update(self._filters_changed)

    def set_options(self, names: tuple[str, ...]) -> None:
        """The components offered in the dropdown (the scene's, in drawing order)."""
        with self._lock:
            if self._closed:
                return
            if names:
                self._quiet = True
                try:
                    self.component_dropdown.options = names
                finally:
                    self._quiet = False
            if self.component is not None:
                self._highlight_component(self.component, redraw=True)  # a mesh replaced

    def _describe(self, name: str) -> str:
        component = self._appliance_view.components.get(name)
        if component is None:
            return "No component."
        return f"**{name}**: {component.description or 'no description'}"

    def focus_view(self) -> CameraView:
        """The camera preset close on this console's selected component."""
        name = self.component_dropdown.value
        if name not in self._appliance_view.components:
            return self.views["Operator view"]
        return focus_view(self._appliance_view.focus_point(name))

    def _step(self, offset: int) -> None:
        """Lock the AT `offset` places from the locked one in rank order (as a click would)."""
        at_id = self.ghosts.step(offset)
        if at_id is not None:
            self.ghosts.on_click(at_id)

    def _filters_changed(self, _: viser.GuiEvent | None = None) -> None:
        if self._quiet:
            return
        with self._lock:
            if self._closed:
                return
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

    def _highlight_component(self, name: str, redraw: bool = False) -> None:
        """This console's own copy of the component's mesh, in the selected colour: it shadows
        the shared mesh for this console only (sent again only for another part, or `redraw`
        when the shared mesh was replaced)."""
        if not redraw and self._highlighted == name and self._highlight is not None:
            return
        previous, self._highlight = self._highlight, None
        if previous is not None:
            previous.remove()
        self._highlight = self._appliance_view.highlight(self.host.scene, name)
        self._highlighted = name

    def select_component(self, name: str) -> None:
        """Show `name` in the dropdown, described and highlighted (no `on_component_select`)."""
        with self._lock:
            if name not in self._appliance_view.components:
                raise OperatorUiError(
                    f"no component {name!r} (known: {list(self._appliance_view.components)})"
                )
            if self._closed:
                return
            self._quiet = True
            try:
                self.component_dropdown.value = name
            finally:
                self._quiet = False
            self.component_markdown.content = self._describe(name)
            self._highlight_component(name)
        self.refresh_part_labels()

    # --- ATs and the lock --------------------------------------------------------------------
    def show_ats(
        self,
        component_name: str,
        vis_T_object: NDArray[np.float64],
        at_set: ATSet | None,
        note: str = "",
    ) -> None:
        """Draw the ATs of `component_name` (object pose `vis_T_object`, 4x4) as this console's
        ghosts, replacing any others; None clears them. `note` (markdown) goes under the set's
        validation verdict."""
        with self._lock:
            if at_set is not None and at_set.component != component_name:
                raise OperatorUiError(
                    f"AT set is for component {at_set.component!r}, not {component_name!r}"
                )
            if self._closed:
                return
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
            self._vis_T_object = vis_T_object
            try:
                self.not_holding_checkbox.disabled = not self._not_holding()
            except RuntimeError as e:  # the client just left: viser removed its GUI first
                if "removed" not in str(e):
                    raise
                return
            self._show_not_holding()
            self._filters_changed()

    def _not_holding(self) -> tuple[AffordanceTemplate, ...]:
        """The shown set's caging grasps that do not hold (only a set without ATs has them)."""
        at_set = self._at_set
        return at_set.not_holding if at_set is not None and not at_set.templates else ()

    def _show_not_holding(self) -> None:
        """Draw the caging grasps that do not hold if asked (grey, never targets), else none."""
        with self._lock:
            if self._closed or self.component is None or self._vis_T_object is None:
                return
            wanted = self._not_holding() if self.not_holding_checkbox.value else ()
            self.not_holding.set_templates(self.component, self._vis_T_object, wanted)
        self.refresh_part_labels()

    def set_unreachable(self, at_keys: frozenset[str] | Mapping[str, str]) -> None:
        with self._lock:
            if not self._closed:
                self.ghosts.set_unreachable(frozenset(at_keys))

    def set_locked(self, at_key: str | None) -> None:
        """Draw `at_key` as the locked target among this console's ghosts, or none (also when
        `at_key` is not one of them)."""
        with self._lock:
            if not self._closed:
                known = at_key is not None and self.ghosts.template(at_key) is not None
                self.ghosts.set_locked(at_key if known else None)
        self.refresh_part_labels()

    def refresh_part_labels(self) -> None:
        """Lay this console's part labels out again (the shared ones or its ghosts changed)."""
        if self.part_labels is not None and not self._closed:
            self.part_labels.refresh()

    def close(self, remove_elements: bool = False) -> None:
        """Stop drawing into this console. `remove_elements` removes its GUI elements and
        ghosts (for a panel on a live host; a disconnected client's are gone with it)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if self.part_labels is not None:
                self.part_labels.close(remove_elements)
            if remove_elements:
                self.ghosts.clear()
                self.not_holding.clear()
                for handle in (*self._handles, self._highlight):
                    if handle is not None:
                        handle.remove()
            self.ghosts.forget()
            self.not_holding.forget()
            self._handles = []
            self._highlight = None
            self._at_set = None
