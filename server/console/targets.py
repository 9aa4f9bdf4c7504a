"""What the consoles show and target: each console's chosen component, its ATs and the lock.

`ConsoleTargets` keeps every console's ghosts, the store's lock and the cell's reachability in
step. Each console (viser client, `ComponentPanel`) chooses its own component: its dropdown
draws that component's newest AT set (unreachable ATs last) in that console only. The lock is
one for every console (one robot, one target): a ghost click or the API locks an AT; its
approach and the Target panel are drawn in the shared scene, so that every operator sees where
the robot is headed while browsing another part, and every console showing its component draws
that ghost locked. A lock does not move the open consoles' choices. Job and reachability events
redraw the consoles showing the part concerned. The console runtime owns it.

`selected_component` is not any one console's choice: it is the consoles' default, the
component a newly connected console opens on when no lock is drawn (with a lock, it opens on
the locked component). It follows the API's and the jobs' choices (`select_component`, a new
set or preview for a part nobody was looking at) and the lock; a console's dropdown does not
move it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import trimesh
from numpy.typing import NDArray

from operator_ui import ConsoleScene
from operator_ui.component_panel import ComponentPanel
from server.console.cell import ConsoleCell
from server.console.cell_view import CellConsoleView
from server.console.shown import ShownSet, ShownSets
from server.console.text import lock_details
from server.storage import ATRecord, ComponentRecord, Store, TargetLock
from sim.affordance_template import AffordanceTemplate, ATSet
from sim.appliance import Component
from sim.component_mesh import load_component_mesh

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class LockView:
    """The lock as the API shows it."""

    lock: TargetLock
    at: ATRecord | None


@dataclass(frozen=True)
class LockedTarget:
    """The lock as every console draws it: an AT of its component's shown set."""

    at_id: int
    key: str
    component: str
    template: AffordanceTemplate
    vis_T_palm: NDArray[np.float64]
    rank: int  # in its shown set, 1 = first

    @property
    def name(self) -> str:
        """As the operator reads it: its part and rank ("A #1")."""
        return f"{self.component} #{self.rank}"


class ConsoleTargets:
    """The consoles' shown components and AT sets, and the lock drawn on them (under the
    console's lock)."""

    def __init__(
        self,
        store: Store,
        scene: ConsoleScene,
        cell_state: ConsoleCell,
        cell_view: CellConsoleView,
        lock: threading.RLock,
        on_retarget: Callable[[], None],
        guard: Callable[[], None] = lambda: None,
    ) -> None:
        """`guard()` raises (ControlError) when the caller may not change the lock now (while
        teleoperation runs, only the holder of control may)."""
        self._guard = guard
        self.store = store
        self.scene = scene
        self.cell_state = cell_state
        self.cell_view = cell_view
        self._lock = lock
        self._on_retarget = on_retarget  # the locked AT changed (a recording starts anew)
        self._default: str | None = None
        self._sets = ShownSets(store, cell_state)
        self.locked: LockedTarget | None = None

    # --- components ---------------------------------------------------------------------------
    def uploaded_components(self) -> list[ComponentRecord]:
        """Uploaded components, oldest first: drawn in that order, the newest version of a name
        (a shipped component's too) is the one shown, as `component_by_name` picks it."""
        uploads = [c for c in self.store.list_components() if c.source == "upload"]
        return sorted(uploads, key=lambda c: c.id)

    def component_by_name(self, name: str) -> ComponentRecord:
        return self._sets.component_by_name(name)  # the newest of that name

    def add_to_scene(self, record: ComponentRecord) -> None:
        mesh: trimesh.Trimesh = load_component_mesh(self.store.mesh_path(record), record.mesh_units)
        component = Component(
            name=record.name,
            description=record.description,
            mesh_path=self.store.mesh_path(record),
            mass=record.mass,
            com_object=record.com_object,
            appliance_T_object=record.appliance_T_object,
            extraction_direction=record.extraction_direction,
            material="",
        )
        self.scene.add_component(component, mesh)

    def component_added(self, record: ComponentRecord) -> None:
        """An uploaded component: show it in the scene (its ATs follow when its job ends); the
        ATs shown of another part are marked stale."""
        with self._lock:
            self.scene.appliance_view.clear_preview()
            self.add_to_scene(record)
            self._sets.forget()  # every other part's set now misses this one
            for panel in self.scene.panels():
                if panel.component not in (None, record.name):
                    self._draw(panel, panel.component)  # type: ignore[arg-type]
        self.scene.notify(f"component {record.name} uploaded; generating its ATs")

    # --- what a console shows -----------------------------------------------------------------
    def shown(self, name: str) -> ShownSet:
        """The set a console choosing component `name` draws (KeyError: no such component)."""
        with self._lock:
            return self._sets.get(name)

    def _draw(self, panel: ComponentPanel, name: str) -> None:
        """Show component `name` and its set in one console, with the lock if it is there."""
        shown = self.shown(name)
        panel.show_ats(name, self.scene.vis_T_object(name), shown.at_set, shown.note)
        panel.set_reachability(frozenset(shown.unreachable), shown.checked)
        locked = self.locked
        here = locked is not None and shown.db_id(locked.key) == locked.at_id
        panel.set_locked(locked.key if here else None)  # type: ignore[union-attr]

    def console_opened(self, panel: ComponentPanel) -> None:
        """A console connected: it opens on the locked component, else on the default."""
        with self._lock:
            name = self.locked.component if self.locked is not None else self._default
            if name is None or name not in self.scene.appliance_view.components:
                name = next(iter(self.scene.appliance_view.components), None)
            if name is not None and not panel.closed:
                self._draw(panel, name)

    def console_selected(self, panel: ComponentPanel, name: str) -> None:
        """A console's operator chose component `name` in its dropdown: that console only."""
        with self._lock:
            self._draw(panel, name)

    def select_component(self, name: str) -> None:
        """Show the latest ATs of component `name` on every console and make it the default
        (the API's, the jobs' and a script's choice; a console's own is `console_selected`)."""
        with self._lock:
            self._sets.forget(name)
            self.shown(name)  # KeyError before anything changes
            self._default = name
            for panel in self.scene.panels():
                self._draw(panel, name)

    @property
    def selected_component(self) -> str | None:
        """The consoles' default component (not any one console's choice: see the module)."""
        return self._default

    def _redraw(self, name: str) -> None:
        """`name`'s set changed: recompute it and redraw the consoles showing it."""
        self._sets.forget(name)
        for panel in self.scene.panels():
            if panel.component == name:
                self._draw(panel, name)

    def _show_preview(self, component_id: int, at_set: ATSet) -> None:
        record = self.store.get_component(component_id)
        with self._lock:
            self._sets.set_preview(record, at_set)  # not in the database: clicks do not lock it

            def takes_preview(current: str | None) -> bool:
                # Not while its operator is looking at another part's final ATs.
                return current in (None, record.name) or not self._sets.has_final_set(current)

            moved = [p for p in self.scene.panels() if takes_preview(p.component)]
            default_moves = takes_preview(self._default)
            if default_moves:
                self._default = record.name
            for panel in moved:
                self._draw(panel, record.name)
            if not moved and not default_moves:
                return
            self.scene.set_details(
                f"**Preview of {record.name}**: {len(at_set.templates)} ATs from a first "
                f"{at_set.stats.trials_run} trials; the full set follows when the job ends."
            )
        self.scene.notify(
            f"first {len(at_set.templates)} ATs for component {record.name} (preview)"
        )

    def on_job_event(self, event: Mapping[str, Any]) -> None:
        """From the job thread: new ATs replace the shown ones in the consoles showing their
        part; a preview (not stored, so not lockable) is shown until its job's full set."""
        if event.get("type") == "preview":
            self._show_preview(int(event["component_id"]), event["at_set"])
            return
        if event.get("type") != "ats":
            return
        record = self.store.get_component(int(event["component_id"]))
        self.cell_state.runner.request(record.id)
        self.scene.notify(f"{event.get('count', 0)} new ATs for component {record.name}")
        with self._lock:
            self._sets.drop_preview(record)
            if self._default is None:
                self._default = record.name
            self._redraw(record.name)
            self.show_lock(self.store.get_lock())

    def on_reachability_done(self, component: str, reachable: int, total: int) -> None:
        """The cell's reachability of `component`'s ATs is known: redraw them (and the Ghosts
        panel's reachable count) where shown."""
        self.scene.notify(
            f"component {component}: {reachable} of {total} ATs reachable "
            f"in cell {self.cell_state.cell.name}"
        )
        with self._lock:
            self._redraw(component)

    def redraw_everything(self) -> None:
        """The appliance moved (a registration): every console's ghosts and the lock again."""
        with self._lock:
            for name in {panel.component for panel in self.scene.panels()} - {None}:
                self._redraw(name)
        self.show_lock(self.store.get_lock())

    # --- target lock --------------------------------------------------------------------------
    def lock_by_key(self, at_key: str, component: str | None = None) -> None:
        """A ghost of `component` (default: the default component) was clicked: lock that AT
        for every console."""
        with self._lock:
            name = component or self._default
            shown = self.shown(name) if name is not None else None
            at_id = shown.db_id(at_key) if shown is not None else None
            if shown is None or at_id is None:
                logger.warning("click on unknown AT %s ignored", at_key)
                return
            reason = shown.unreachable.get(at_key)
            if reason is not None and not self.cell_state.click_confirms(at_id):
                self.scene.set_details(
                    f"**{at_key} is not reachable** in cell {self.cell_state.cell.name}: "
                    f"{reason}\n\nClick it again within 10 s to lock it anyway."
                )
                return
            self.set_lock(at_id, by="console", confirm_unreachable=True)

    def console_clicked(self, panel: ComponentPanel, at_key: str) -> None:
        """A ghost click (or next/previous) in one console: of the component it shows."""
        if panel.component is not None:
            self.lock_by_key(at_key, panel.component)

    def set_lock(self, at_id: int | None, by: str, confirm_unreachable: bool = False) -> LockView:
        """Lock `at_id` (None releases); an AT known unreachable in the cell needs
        `confirm_unreachable` (else UnreachableLockError). New consoles (and the API's default)
        then open on its component; the open ones keep their choice."""
        self._guard()
        with self._lock:
            if at_id is not None:
                self.cell_state.check_lock(at_id, confirm_unreachable)
            before = self.store.get_lock().at_id
            lock = self.store.set_lock(at_id, by)
            if lock.at_id != before:
                self._on_retarget()
            if lock.component_id is not None:
                self._default = self.store.get_component(lock.component_id).name
            self.show_lock(lock)
            return self.lock_view(lock)

    def lock_view(self, lock: TargetLock | None = None) -> LockView:
        lock = lock or self.store.get_lock()
        return LockView(lock, self.store.get_at(lock.at_id) if lock.at_id is not None else None)

    def _locked_target(self, lock: TargetLock) -> LockedTarget | None:
        """The lock as drawn: None unless its AT is in its component's shown set."""
        if lock.at_id is None or lock.component_id is None:
            return None
        name = self.store.get_component(lock.component_id).name
        if name not in self.scene.appliance_view.components:
            return None
        shown = self.shown(name)
        if shown.at_set is None or shown.db_id(lock.at_key) != lock.at_id:
            return None
        rank, template = next(
            (i, t) for i, t in enumerate(shown.at_set.templates, 1) if t.id == lock.at_key
        )
        vis_T_palm = self.scene.vis_T_object(name) @ template.object_T_palm
        return LockedTarget(lock.at_id, lock.at_key, name, template, vis_T_palm, rank)

    def show_lock(self, lock: TargetLock) -> None:
        """Draw `lock` for every console: the Target panel, the approach, the locked ghost in
        the consoles showing its component."""
        with self._lock:
            self.locked = target = self._locked_target(lock)
            # The panel text first: it is the operator's immediate feedback; the ghosts' colours
            # (a heavier update for the browser) follow in the next message.
            if target is None:
                self.scene.set_details(
                    "**No target locked.** Click a ghost hand to lock it as the target."
                )
                self.scene.set_locked(None)
            else:
                self.scene.set_details(
                    lock_details(target.template) + f"\n- {self.cell_view.reach_line(target.at_id)}"
                )
                self.scene.set_locked(
                    target.key,
                    target.vis_T_palm,
                    target.template.approach.standoff_m,
                    component=target.component,
                )
            for panel in self.scene.panels():
                mine = target is not None and panel.component == target.component
                panel.set_locked(target.key if mine else None)  # type: ignore[union-attr]
