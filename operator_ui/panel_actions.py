"""How a panel's controls run their actions: as the console that clicked, errors shown to the
operator."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

RunAs = Callable[[int | None, Callable[[], Any]], Any]
"""`run_as(client_id, action)`: run a shared panel's action as the console that clicked it."""


def run_directly(client_id: int | None, action: Callable[[], Any]) -> Any:
    """A RunAs for panels without consoles to act as (tests, a stand-alone scene)."""
    return action()


def run_reporting(action: Callable[[], None], notify: Callable[[str], None]) -> None:
    """Run a panel action; an error is shown to the operator and the console keeps running."""
    try:
        action()
    except Exception as e:  # any failure of a device or a request ends up here, reported
        notify(str(e))
