"""The cell's part of the console: the Cell panel (status, reachability progress, registration
by the pointer), the lock panel's reachability line and the cell as the API shows it."""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import viser

from operator_ui.cell_panel import CellActions, CellPanel
from operator_ui.panel_actions import RunAs, run_directly
from server.calibration.cell_registration import PointerRegistration, casing_corners
from server.calibration.registration_bounds import RegistrationBoundsError
from server.console.cell import CONFIRM_WINDOW_S, ConsoleCell


class CellConsoleView:
    """Built by the console runtime; `arm_positions()` reads the arm (rad), `notify(text)`
    shows a message in every console, `on_registered()` redraws the scene after a
    registration."""

    def __init__(
        self,
        server: viser.ViserServer,
        cell: ConsoleCell,
        panels: Sequence[Any],
        arm_positions: Callable[[], Sequence[float]],
        notify: Callable[[str], None],
        on_registered: Callable[[], None] = lambda: None,
        run_as: RunAs = run_directly,
        require_control: Callable[[str], None] = lambda action: None,
    ) -> None:
        """`run_as` runs a panel click as the console that clicked; `require_control(action)`
        raises (ControlError) unless the caller may register the cell now."""
        self.cell = cell
        self._notify = notify
        self._on_registered = on_registered
        self._require_control = require_control
        self._confirm_until = 0.0
        self.pointer = PointerRegistration(cell, arm_positions)
        self.panel = CellPanel(
            server,
            casing_corners(panels),
            CellActions(self.record_pointer, self.fit_pointer, self.clear_pointer),
            notify,
            run_as,
        )
        self.panel.show_status(cell.status_markdown())

    def show_event(self, component: str, event: Mapping[str, Any]) -> None:
        """A reachability runner event of `component` in the panel."""
        if event.get("type") == "reachability_done":
            self.panel.show_progress(
                f"{component}: {event['reachable']} of {event['total']} ATs reachable "
                f"({event['seconds']:.1f} s)"
            )
        else:
            self.panel.show_progress(
                f"Checking reachability of {component}: {event['done']} of {event['total']} ATs"
            )

    def register(
        self, appliance_points: Any, world_points: Any, note: str = "", confirm: bool = False
    ) -> None:
        """Typed points (the API): fit, store, use (RegistrationError if unusable,
        RegistrationBoundsError if out of bounds and not `confirm`)."""
        self._require_control("registering the cell")
        fit = self.cell.register(appliance_points, world_points, note, confirm)
        self._registered(fit.summary())

    def record_pointer(self, appliance_point: Any) -> None:
        self._require_control("registering the cell")
        tip = self.pointer.record(appliance_point)
        self.panel.show_points(self.pointer.appliance_points, self.pointer.world_points)
        self._notify(f"pointer tip at ({tip[0]:.3f}, {tip[1]:.3f}, {tip[2]:.3f}) m recorded")

    def fit_pointer(self) -> None:
        """Fit the pointer's pairs; a fit out of bounds is stored on a second click within
        CONFIRM_WINDOW_S (the first one says why)."""
        self._require_control("registering the cell")
        now = time.monotonic()
        confirm, self._confirm_until = now <= self._confirm_until, 0.0
        try:
            summary = self.pointer.fit(confirm)
        except RegistrationBoundsError as e:
            self._confirm_until = now + CONFIRM_WINDOW_S
            raise RegistrationBoundsError(
                f"{e}: click Fit and store again within {CONFIRM_WINDOW_S:g} s to store it"
            ) from e
        self._registered(summary)
        self.panel.show_points([], [])

    def clear_pointer(self) -> None:
        self._require_control("registering the cell")
        self.pointer.clear()
        self.panel.show_points([], [])

    def _registered(self, summary: str) -> None:
        self.panel.show_status(self.cell.status_markdown())
        self._on_registered()
        self._notify(f"appliance registered: {summary}")

    def reach_line(self, at_id: int) -> str:
        """One line for the lock panel: is the AT reachable in the cell."""
        name = self.cell.cell.name
        result = self.cell.reachability(at_id)
        if result is None:
            return f"reachability in cell {name}: not computed yet"
        if result.reachable:
            return f"reachable in cell {name}"
        return f"**NOT reachable** in cell {name}: {result.reason}"

    def as_json(self) -> dict[str, Any]:
        cell, registration = self.cell.cell, self.cell.registration
        return {
            "name": cell.name,
            "source": str(cell.source) if cell.source else None,
            "torso_angle": cell.torso_angle,
            "world_T_robot_base": cell.world_T_robot_base.tolist(),
            "world_T_appliance": cell.world_T_appliance.tolist(),
            "tool0_T_palm": cell.tool0_T_palm.tolist(),
            "reachability_key": self.cell.runner.key,
            "registration": None
            if registration is None
            else {
                "id": registration.id,
                "created_at": registration.created_at.isoformat(),
                "points": len(registration.residuals),
                "residuals_m": registration.residuals.tolist(),
                "note": registration.note,
            },
        }


__all__ = ["CellConsoleView"]
