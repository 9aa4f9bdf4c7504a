"""Errors raised by the simulation and AT generation package."""

from __future__ import annotations


class SimError(Exception):
    """Base error of the sim package."""


class MeshError(SimError, ValueError):
    """A component mesh is malformed or outside what generation accepts."""


class AssetError(SimError, ValueError):
    """A shipped or user data file (appliance, hand spec) is malformed."""


class ATFileError(SimError, ValueError):
    """An Affordance Template file is malformed or of an unsupported version."""


class ArmModelError(SimError, ValueError):
    """An arm model figure (torso angle, tool mounting, joint chain) is out of its range."""


class ExecutorError(SimError, RuntimeError):
    """The chosen executor cannot run (Ray not installed, its cluster unreachable)."""
