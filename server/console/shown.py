"""The AT set a console draws for a component: its newest stored set, unreachable ATs last, with
the staleness note and the database ids, or a running job's preview until the set is stored.
Computed once per component and kept until an event changes it (`forget`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from server.console.cell import ConsoleCell
from server.jobs.staleness import parts_added_since, stale_note
from server.storage import ComponentRecord, Store
from sim.affordance_template import ATSet


@dataclass(frozen=True)
class ShownSet:
    """What a console choosing `component` draws: its newest AT set (unreachable ATs last),
    or a job's preview until the set is stored (`at_ids` then empty: not lockable), or none."""

    component: str
    at_set: ATSet | None
    note: str = ""
    at_ids: Mapping[str, int] = field(default_factory=dict)  # AT key -> database id
    unreachable: Mapping[str, str] = field(default_factory=dict)  # AT key -> why
    checked: int | None = None  # ATs whose reachability in the cell is known (None: a preview)

    def db_id(self, at_key: str) -> int | None:
        return self.at_ids.get(at_key)


class ShownSets:
    """`ShownSet`s by component name (the caller serialises access: the console's lock)."""

    def __init__(self, store: Store, cell_state: ConsoleCell) -> None:
        self.store = store
        self.cell_state = cell_state
        self._sets: dict[str, ShownSet] = {}
        self._previews: dict[int, ATSet] = {}  # component id -> a running job's first ATs

    def component_by_name(self, name: str) -> ComponentRecord:
        matches = [c for c in self.store.list_components() if c.name == name]
        if not matches:
            raise KeyError(f"no component named {name!r}")
        return max(matches, key=lambda c: c.id)  # the newest of that name

    def get(self, name: str) -> ShownSet:
        """The set shown for component `name` (KeyError: no such component)."""
        if name not in self._sets:
            self._sets[name] = self._compute(name)
        return self._sets[name]

    def forget(self, name: str | None = None) -> None:
        """Recompute `name`'s set (every component's with None) when next asked for."""
        if name is None:
            self._sets.clear()
        else:
            self._sets.pop(name, None)

    def set_preview(self, record: ComponentRecord, at_set: ATSet) -> None:
        self._previews[record.id] = at_set
        self.forget(record.name)

    def drop_preview(self, record: ComponentRecord) -> None:
        self._previews.pop(record.id, None)
        self.forget(record.name)

    def has_final_set(self, name: str) -> bool:
        return self.store.has_at_set(self.component_by_name(name).id)

    def _compute(self, name: str) -> ShownSet:
        record = self.component_by_name(name)
        at_set_record = self.store.latest_at_set_record(record.id)
        if at_set_record is None:
            return ShownSet(name, self._previews.get(record.id))
        templates = at_set_record.at_set.templates
        at_ids = {t.id: db_id for t, db_id in zip(templates, at_set_record.at_ids, strict=True)}
        # Unreachable ATs last, so that they are never offered first.
        at_set, unreachable, checked = self.cell_state.ordered(record.id, at_set_record)
        added = parts_added_since(at_set_record.created_at, record, self.store.list_components())
        return ShownSet(name, at_set, stale_note(added), at_ids, unreachable, checked)
