"""What the console shows and targets: the chosen component, its ATs and the locked AT.

`ConsoleTargets` keeps the scene's ghosts, the store's lock and the cell's reachability in step:
a component choice (dropdown or API) shows its newest AT set, unreachable ATs last; a ghost
click or the API locks an AT for every console; job and reachability events redraw the shown
set. The console runtime (server/console.py) owns it and routes callbacks to it.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import trimesh

from operator_ui import ConsoleScene
from server.at_staleness import parts_added_since, stale_note
from server.console_cell import ConsoleCell
from server.console_cell_view import CellConsoleView
from server.console_text import lock_details
from server.storage import ATRecord, ComponentRecord, Store, TargetLock
from sim.affordance_template import ATSet
from sim.appliance import Component
from sim.component_mesh import load_component_mesh

logger = logging.getLogger(__name__)


@dataclass(frozen=True)
class LockView:
    """The lock as the API shows it."""

    lock: TargetLock
    at: ATRecord | None


class ConsoleTargets:
    """The shown component and AT set, and the lock drawn on it (under the console's lock)."""

    def __init__(
        self,
        store: Store,
        scene: ConsoleScene,
        cell_state: ConsoleCell,
        cell_view: CellConsoleView,
        lock: threading.RLock,
        on_retarget: Callable[[], None],
    ) -> None:
        self.store = store
        self.scene = scene
        self.cell_state = cell_state
        self.cell_view = cell_view
        self._lock = lock
        self._on_retarget = on_retarget  # the locked AT changed (a recording starts anew)
        self._selected: str | None = None
        self._at_ids: dict[str, int] = {}  # AT key in the shown set -> database id
        self._unreachable: dict[str, str] = {}  # AT key of the shown set -> why

    # --- components ---------------------------------------------------------------------------
    def uploaded_components(self) -> list[ComponentRecord]:
        """Uploaded components, oldest first: drawn in that order, the newest version of a name
        (a shipped component's too) is the one shown, as `component_by_name` picks it."""
        uploads = [c for c in self.store.list_components() if c.source == "upload"]
        return sorted(uploads, key=lambda c: c.id)

    def component_by_name(self, name: str) -> ComponentRecord:
        matches = [c for c in self.store.list_components() if c.name == name]
        if not matches:
            raise KeyError(f"no component named {name!r}")
        return max(matches, key=lambda c: c.id)  # the newest of that name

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
            if self._selected not in (None, record.name):
                self.select_component(self._selected)
        self.scene.notify(f"component {record.name} uploaded; generating its ATs")

    def select_component(self, name: str) -> None:
        """Show the latest ATs of component `name` (viser dropdown or API)."""
        with self._lock:
            record = self.component_by_name(name)
            at_set_record = self.store.latest_at_set_record(record.id)
            self._selected = name
            self._unreachable = {}
            if at_set_record is None:
                self._at_ids = {}
                self.scene.show_ats(name, None)
            else:
                templates = at_set_record.at_set.templates
                self._at_ids = {
                    t.id: db_id for t, db_id in zip(templates, at_set_record.at_ids, strict=True)
                }
                # Unreachable ATs last, so that they are never offered first.
                at_set, self._unreachable = self.cell_state.ordered(record.id, at_set_record)
                added = parts_added_since(
                    at_set_record.created_at, record, self.store.list_components()
                )
                self.scene.show_ats(name, at_set, stale_note(added))
            self.scene.ghosts.set_unreachable(self._unreachable)
            self.show_lock(self.store.get_lock())

    @property
    def selected_component(self) -> str | None:
        return self._selected

    def at_id(self, at_key: str) -> int | None:
        """The database id of an AT of the shown set (None for a preview's or an unknown key)."""
        return self._at_ids.get(at_key)

    def _show_preview(self, component_id: int, at_set: ATSet) -> None:
        record = self.store.get_component(component_id)
        with self._lock:
            if self._selected not in (None, record.name) and self.store.has_at_set(
                self.component_by_name(self._selected).id
            ):
                return  # the operator is looking at another part's final ATs
            self._selected = record.name
            self._at_ids = {}  # preview ATs are not in the database: clicks do not lock them
            self.scene.show_ats(record.name, at_set)
            self.scene.set_details(
                f"**Preview of {record.name}**: {len(at_set.templates)} ATs from a first "
                f"{at_set.stats.trials_run} trials; the full set follows when the job ends."
            )
        self.scene.notify(
            f"first {len(at_set.templates)} ATs for component {record.name} (preview)"
        )

    def on_job_event(self, event: Mapping[str, Any]) -> None:
        """From the job thread: new ATs replace the shown ones when they are for the shown part;
        a preview (not stored, so not lockable) is shown until its job's full set arrives."""
        if event.get("type") == "preview":
            self._show_preview(int(event["component_id"]), event["at_set"])
            return
        if event.get("type") != "ats":
            return
        record = self.store.get_component(int(event["component_id"]))
        self.cell_state.runner.request(record.id)
        self.scene.notify(f"{event.get('count', 0)} new ATs for component {record.name}")
        if self._selected in (None, record.name):
            self.select_component(record.name)

    def on_reachability_done(self, component: str, reachable: int, total: int) -> None:
        """The cell's reachability of `component`'s ATs is known: redraw them if shown."""
        self.scene.notify(
            f"component {component}: {reachable} of {total} ATs reachable "
            f"in cell {self.cell_state.cell.name}"
        )
        if self._selected == component:
            self.select_component(component)

    # --- target lock --------------------------------------------------------------------------
    def lock_by_key(self, at_key: str) -> None:
        """A ghost was clicked: lock that AT of the shown set for every console."""
        at_id = self._at_ids.get(at_key)
        if at_id is None:
            logger.warning("click on unknown AT %s ignored", at_key)
            return
        reason = self._unreachable.get(at_key)
        if reason is not None and not self.cell_state.click_confirms(at_id):
            self.scene.set_details(
                f"**{at_key} is not reachable** in cell {self.cell_state.cell.name}: {reason}\n\n"
                "Click it again within 10 s to lock it anyway."
            )
            return
        self.set_lock(at_id, by="console", confirm_unreachable=True)

    def set_lock(self, at_id: int | None, by: str, confirm_unreachable: bool = False) -> LockView:
        """Lock `at_id` (None releases); an AT known unreachable in the cell needs
        `confirm_unreachable` (else UnreachableLockError)."""
        with self._lock:
            if at_id is not None:
                self.cell_state.check_lock(at_id, confirm_unreachable)
            before = self.store.get_lock().at_id
            lock = self.store.set_lock(at_id, by)
            if lock.at_id != before:
                self._on_retarget()
            if lock.at_id is not None:
                at = self.store.get_at(lock.at_id)
                component = self.store.get_component(at.component_id)
                if component.name != self._selected:
                    self.select_component(component.name)
            self.show_lock(lock)
            return self.lock_view(lock)

    def lock_view(self, lock: TargetLock | None = None) -> LockView:
        lock = lock or self.store.get_lock()
        return LockView(lock, self.store.get_at(lock.at_id) if lock.at_id is not None else None)

    def show_lock(self, lock: TargetLock) -> None:
        key = (
            lock.at_key
            if lock.at_id is not None and self._at_ids.get(lock.at_key) == lock.at_id
            else None
        )
        # The panel text first: it is the operator's immediate feedback; the ghosts' colours
        # (a heavier update for the browser) follow in the next message.
        if key is None:
            self.scene.set_details(
                "**No target locked.** Click a ghost hand to lock it as the target."
            )
        else:
            self.scene.set_details(
                lock_details(self.store.get_at(lock.at_id).template)
                + f"\n- {self.cell_view.reach_line(lock.at_id)}"
            )
        self.scene.set_locked(key)
