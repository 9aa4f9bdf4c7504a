"""Who may do what from the console's panels: the holder of control, and while teleoperation
runs, only the holder, for the actions that move the robot's targets or its guard."""

from __future__ import annotations

from collections.abc import Callable

from server.core.client_identity import current_credential
from server.safety.lease import ControlError, ControlLease


class ConsoleAccess:
    def __init__(self, control: ControlLease, teleop_running: Callable[[], bool]) -> None:
        self._control, self._teleop_running = control, teleop_running

    def require_control(self, action: str) -> None:
        """ControlError unless the caller (its credential) holds control."""
        self._control.check(current_credential(), action)

    def require_cell_control(self, action: str) -> None:
        """Registering the cell moves the workspace guard: only the holder of control, and
        never while teleoperation runs."""
        if self._teleop_running():
            raise ControlError(f"{action} refused: stop teleoperation first")
        self.require_control(action)

    def guard_lock_change(self) -> None:
        """While teleoperation runs the lock (the operator's target) is the holder's."""
        if self._teleop_running():
            self.require_control("changing the lock while teleoperation runs")
