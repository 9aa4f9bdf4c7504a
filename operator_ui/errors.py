"""Errors of the operator console's scene code."""

from __future__ import annotations


class OperatorUiError(ValueError):
    """Base of the operator_ui errors."""


class UrdfModelError(OperatorUiError):
    """A URDF the console cannot display (unsupported joint or geometry, broken tree)."""


class CellLayoutError(OperatorUiError):
    """A robot cell layout file that is missing, malformed or inconsistent."""
