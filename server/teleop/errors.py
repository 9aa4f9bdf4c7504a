"""The teleoperation package's error."""

from __future__ import annotations

from server.errors import ConsoleError


class TeleopError(ConsoleError):
    """Teleoperation cannot do what was asked (latched, not in control, a device or a file is
    missing or broken)."""
