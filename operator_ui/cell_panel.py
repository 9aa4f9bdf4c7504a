"""The "Cell" folder: the cell and its registration, reachability progress, and registering the
appliance by touching its casing corners with the pointer on the palm."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser
from numpy.typing import NDArray

from operator_ui.panel_actions import RunAs, run_directly, run_reporting


@dataclass(frozen=True)
class CellActions:
    """What the panel's controls call (each may raise; the panel shows the message).

    `record(point)`: pair appliance point (3,) m with where the pointer tip is now;
    `fit()`: fit, store and use the registration from the recorded pairs; `clear()`."""

    record: Callable[[NDArray[np.float64]], None]
    fit: Callable[[], None]
    clear: Callable[[], None]


def corner_label(point: Sequence[float]) -> str:
    """A casing corner as the dropdown shows it, e.g. "right front top (0.26, -0.19, 0.30) m"."""
    x, y, z = point
    where = f"{'right' if x > 0 else 'left'} {'back' if y > 0 else 'front'} "
    where += "top" if z > 0.01 else "bottom"
    return f"{where} ({x:.2f}, {y:.2f}, {z:.2f}) m"


class CellPanel:
    """Status markdown (`show_status`), progress markdown (`show_progress`) and the registration
    controls over the casing `corners` (N, 3) m in the appliance frame."""

    def __init__(
        self,
        server: viser.ViserServer,
        corners: NDArray[np.float64],
        actions: CellActions,
        notify: Callable[[str], None],
        run_as: RunAs = run_directly,
    ) -> None:
        """`run_as`: each click runs as the console that clicked (server/console/teleop.py)."""
        gui = server.gui
        self._notify = notify
        self._run_as = run_as
        self._corners = {corner_label(c): np.asarray(c, dtype=np.float64) for c in corners}
        with gui.add_folder("Cell", expand_by_default=False):
            self.status = gui.add_markdown("")
            self.progress = gui.add_markdown("")
            self.corner = gui.add_dropdown("Casing corner", tuple(self._corners))
            self.record_button = gui.add_button("Record pointer tip")
            self.record_button.on_click(
                lambda event: self._run(event, lambda: actions.record(self.selected_corner()))
            )
            self.fit_button = gui.add_button("Fit and store")
            self.fit_button.on_click(lambda event: self._run(event, actions.fit))
            self.clear_button = gui.add_button("Clear points")
            self.clear_button.on_click(lambda event: self._run(event, actions.clear))
            self.points = gui.add_markdown("No points recorded.")

    def selected_corner(self) -> NDArray[np.float64]:
        return self._corners[self.corner.value].copy()

    def _run(self, event: Any, action: Callable[[], None]) -> None:
        run_reporting(lambda: self._run_as(event.client_id, action), self._notify)

    def show_status(self, markdown: str) -> None:
        self.status.content = markdown

    def show_progress(self, markdown: str) -> None:
        self.progress.content = markdown

    def show_points(self, appliance: Sequence[Sequence[float]], world: Sequence[Sequence[float]]):
        """The recorded pairs (appliance -> world, m)."""
        if not appliance:
            self.points.content = "No points recorded."
            return
        rows = [
            f"- {corner_label(a)} -> ({w[0]:.3f}, {w[1]:.3f}, {w[2]:.3f}) m"
            for a, w in zip(appliance, world, strict=True)
        ]
        self.points.content = f"{len(rows)} points (3 or more spanning a plane):\n\n" + "\n".join(
            rows
        )


__all__ = ["CellActions", "CellPanel", "corner_label"]
