"""Which parts an AT set was generated without: the appliance's components added (or replaced by
an upload of the same name) after the set. Its trials and validation did not have them as
obstacles, so its ATs are not checked against them."""

from __future__ import annotations

from collections.abc import Sequence
from datetime import datetime

from server.storage import ComponentRecord


def parts_added_since(
    generated_at: datetime, component: ComponentRecord, components: Sequence[ComponentRecord]
) -> tuple[str, ...]:
    """Names (sorted) of the other components in `component`'s appliance that were stored after
    `generated_at` (when `component`'s AT set was stored); () for a free-standing component."""
    if component.appliance_id is None:
        return ()
    return tuple(
        sorted(
            {
                c.name
                for c in components
                if c.appliance_id == component.appliance_id
                and c.name != component.name
                and c.created_at > generated_at
            }
        )
    )


def stale_note(names: Sequence[str]) -> str:
    """The console's line for a set generated before `names` were added ("" if none)."""
    if not names:
        return ""
    parts = ", ".join(names)
    return (
        f"**Stale:** generated before {parts} {'was' if len(names) == 1 else 'were'} added: "
        "these ATs were not checked against it (a ghost may pass through it)."
    )
