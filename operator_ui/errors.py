"""Errors of the operator console's scene code, and viser's refusal of a removed element."""

from __future__ import annotations


class OperatorUiError(ValueError):
    """Base of the operator_ui errors."""


class UrdfModelError(OperatorUiError):
    """A URDF the console cannot display (unsupported joint or geometry, broken tree)."""


class CellLayoutError(OperatorUiError):
    """A robot cell layout file that is missing, malformed or inconsistent."""


def gui_removed(error: RuntimeError) -> bool:
    """Whether `error` is viser refusing a write to a GUI element it removed: the console has
    just left (viser removes its GUI before the panel is closed)."""
    return "removed" in str(error)
