"""The console's cell: the cell file with the newest stored registration applied, the ATs'
reachability in it (computed in the background), and the confirmation an unreachable lock needs.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
import time

import numpy as np
from numpy.typing import ArrayLike

from mapping.reachability import Reachability
from mapping.registration import ApplianceRegistration, register_appliance
from operator_ui.cell import CellLayout, cell_path, load
from server.calibration.registration_bounds import RegistrationBounds
from server.errors import ConsoleError
from server.jobs.reachability import EventCallback, ReachabilityRunner
from server.storage import ATSetRecord, Store
from server.storage.cell_store import CellRegistrationRecord, CellStore
from sim import appliance as appliance_data
from sim.affordance_template import ATSet
from sim.arm_guard import ArmWorkspaceGuard

logger = logging.getLogger(__name__)

CONFIRM_WINDOW_S = 10.0
"""A second click on the same unreachable ghost within this many seconds locks it."""


class UnreachableLockError(ConsoleError):
    """Locking an AT the arm cannot reach in the cell needs an explicit confirmation."""


def effective_cell(
    file_cell: CellLayout, registration: CellRegistrationRecord | None
) -> CellLayout:
    """The cell file with the registered appliance pose, when there is a registration."""
    if registration is None:
        return file_cell
    return file_cell.with_appliance_pose(registration.world_T_appliance)


class ConsoleCell:
    """Owns the cell the console uses and the reachability of its ATs.

    `cell_setting`: the ATCONSOLE_CELL path (empty: the shipped cell). Raises CellLayoutError
    for a bad cell file. `on_event` receives the runner's reachability events.
    """

    def __init__(
        self,
        cell_setting: str,
        store: Store,
        on_event: EventCallback | None,
        bounds: RegistrationBounds | None = None,
    ) -> None:
        """`bounds`: how far a registration may move the appliance unless confirmed."""
        self.bounds = bounds or RegistrationBounds()
        self.file_cell = load(cell_path(cell_setting))
        self.store = CellStore(store)
        self._db = store
        self.registration = self.store.latest_registration(self.file_cell.name)
        self.cell = effective_cell(self.file_cell, self.registration)
        self.runner = ReachabilityRunner(store, self.cell, on_event)
        self._confirm: tuple[int, float] | None = None
        self._lock = threading.Lock()
        self._guard: ArmWorkspaceGuard | None = None

    def start(self) -> None:
        """Start the runner and queue every stored component (those already computed for this
        cell are recomputed too: the check may have changed with the code)."""
        self.runner.start()
        for component in self._db.list_components():
            self.runner.request(component.id)

    def stop(self) -> None:
        self.runner.stop()
        with self._lock:
            guard, self._guard = self._guard, None
        if guard is not None:
            guard.close()

    def guard(self, floor_z: float) -> ArmWorkspaceGuard:
        """The teleoperation collision guard for the current cell (built on first use, rebuilt
        after a registration): arm and hand links against the housing and the floor, the fingers
        stopped by the appliance's parts."""
        with self._lock:
            if self._guard is None:
                cell = self.cell
                self._guard = ArmWorkspaceGuard.for_appliance(
                    str(cell.arm_urdf_path),
                    cell.world_T_torso,
                    cell.world_T_appliance,
                    appliance_data.load(cell.appliance_path),
                    cell.tool0_T_palm,
                    floor_z=floor_z,
                )
            return self._guard

    # --- registration -------------------------------------------------------------------------
    def register(
        self,
        appliance_points: ArrayLike,
        world_points: ArrayLike,
        note: str = "",
        confirm: bool = False,
    ) -> ApplianceRegistration:
        """Fit and store the appliance pose (RegistrationError for unusable points), use it
        from now on and recompute every component's reachability. A pose out of `bounds` of
        the cell file's is refused (RegistrationBoundsError) unless `confirm`."""
        fit = register_appliance(appliance_points, world_points)
        if not confirm:
            self.bounds.check(self.file_cell.world_T_appliance, fit.world_T_appliance)
        record = self.store.save_registration(
            self.file_cell.name,
            fit.world_T_appliance,
            fit.appliance_points,
            fit.world_points,
            fit.residuals,
            note,
        )
        with self._lock:
            self.registration = record
            self.cell = effective_cell(self.file_cell, record)
            self.runner.set_cell(self.cell)
            old_guard, self._guard = self._guard, None
        if old_guard is not None:
            # A session still using it holds from now on (a failing guard holds): teleoperation
            # restarts in the registered cell.
            old_guard.close()
        logger.info("appliance registered in cell %s: %s", self.file_cell.name, fit.summary())
        for component in self._db.list_components():
            self.runner.request(component.id)
        return fit

    # --- reachability -------------------------------------------------------------------------
    def ordered(self, component_id: int, record: ATSetRecord) -> tuple[ATSet, dict[str, str], int]:
        """The set with the ATs known to be unreachable moved behind the others (rank order
        kept within each group), {AT key: reason} of those and how many ATs have a known
        reachability. Queues the component when some have none for this cell yet."""
        known = self.runner.known(list(record.at_ids))
        if len(known) < len(record.at_ids):
            self.runner.request(component_id)
        keyed = dict(zip(record.at_ids, record.at_set.templates, strict=True))
        unreachable = {
            keyed[at_id].id: result.reason
            for at_id, result in known.items()
            if not result.reachable
        }
        templates = sorted(record.at_set.templates, key=lambda t: t.id in unreachable)
        ordered = dataclasses.replace(record.at_set, templates=tuple(templates))
        return ordered, unreachable, len(known)

    def reachability(self, at_id: int) -> Reachability | None:
        """The AT's reachability in the current cell, or None while not computed."""
        return self.runner.known([at_id]).get(at_id)

    def check_lock(self, at_id: int, confirmed: bool) -> None:
        """Raise UnreachableLockError when `at_id` is known unreachable and not `confirmed`."""
        result = self.reachability(at_id)
        if result is not None and not result.reachable and not confirmed:
            raise UnreachableLockError(
                f"AT {at_id} is not reachable in cell {self.cell.name}: {result.reason}. "
                "Lock it anyway only if you know better (confirm_unreachable)."
            )

    def click_confirms(self, at_id: int, now: float | None = None) -> bool:
        """Whether this click on unreachable AT `at_id` is the confirming second click."""
        now = time.monotonic() if now is None else now
        with self._lock:
            previous, self._confirm = self._confirm, (at_id, now)
            if previous is not None and previous[0] == at_id:
                if now - previous[1] <= CONFIRM_WINDOW_S:
                    self._confirm = None
                    return True
        return False

    def status_markdown(self) -> str:
        """The cell panel's text: cell, registration and its residuals."""
        cell = self.cell
        position = np.round(cell.world_T_appliance[:3, 3], 3).tolist()
        lines = [f"**Cell {cell.name}** (torso {cell.torso_angle:.2f} rad)"]
        if self.registration is None:
            lines.append(f"- appliance at {position} m (from the cell file, not registered)")
        else:
            r = self.registration.residuals * 1e3
            when = self.registration.created_at.strftime("%Y-%m-%d %H:%M")
            lines.append(
                f"- appliance at {position} m, registered {when} from {len(r)} points: "
                f"residual RMS {np.sqrt(np.mean(r**2)):.1f} mm, max {r.max():.1f} mm"
            )
        return "\n".join(lines)


__all__ = [
    "CONFIRM_WINDOW_S",
    "ConsoleCell",
    "UnreachableLockError",
    "effective_cell",
]
