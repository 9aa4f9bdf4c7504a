"""Registering the appliance from the console: casing corners paired with where the pointer
tip on the palm is when the operator records (the arm jogged there), then fitted and stored."""

from __future__ import annotations

import itertools
import threading
from collections.abc import Callable, Sequence
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.arm_kinematics import ArmKinematics
from mapping.registration import (
    POINTER_TIP_IN_PALM,
    ApplianceRegistration,
    RegistrationError,
    pointer_tip_in_world,
)
from operator_ui.cell import CellLayout


class RegistrableCell(Protocol):
    """The console's cell as a registration sees it (server/console/cell.py's ConsoleCell): the
    layout in use and the fit that stores a new appliance pose."""

    cell: CellLayout

    def register(
        self, appliance_points: ArrayLike, world_points: ArrayLike, note: str = ""
    ) -> ApplianceRegistration: ...


def casing_corners(panels: Sequence[Any]) -> NDArray[np.float64]:
    """The 8 corners (appliance frame, m) of the box bounding the housing panels."""
    signs = np.array(list(itertools.product((-1.0, 1.0), repeat=3)))
    points = np.concatenate(
        [
            (signs * (np.asarray(p.size) / 2.0)) @ p.appliance_T_panel[:3, :3].T
            + p.appliance_T_panel[:3, 3]
            for p in panels
        ]
    )
    low, high = points.min(axis=0), points.max(axis=0)
    return low + signs.clip(0.0) * (high - low)


class PointerRegistration:
    """Recorded (appliance point, world point) pairs of one registration in the console.

    `arm_positions()` reads the arm's joint angles (7,) rad; the pointer tip is
    `pointer_tip` m in the palm frame of the cell's hand mounting."""

    def __init__(
        self,
        cell: RegistrableCell,
        arm_positions: Callable[[], Sequence[float]],
        pointer_tip: Sequence[float] = POINTER_TIP_IN_PALM,
    ) -> None:
        self._cell = cell
        self._arm_positions = arm_positions
        self._tip = tuple(float(v) for v in pointer_tip)
        self._lock = threading.Lock()
        self.appliance_points: list[list[float]] = []
        self.world_points: list[list[float]] = []

    def record(self, appliance_point: Sequence[float]) -> NDArray[np.float64]:
        """Pair `appliance_point` with the pointer tip now; returns the tip (3,) m, world."""
        q = np.asarray(self._arm_positions(), dtype=np.float64)
        if q.shape != (7,) or not np.all(np.isfinite(q)):
            raise RegistrationError(f"the arm reports no usable joint angles: {q.tolist()}")
        cell = self._cell.cell
        palm = ArmKinematics(tool0_T_tool=cell.tool0_T_palm)
        tip = pointer_tip_in_world(cell.world_T_torso, palm, q, self._tip)
        with self._lock:
            self.appliance_points.append([float(v) for v in appliance_point])
            self.world_points.append(tip.tolist())
        return tip

    def fit(self, confirm: bool = False) -> str:
        """Fit, store and use the registration; returns its summary (RegistrationError if the
        points are unusable, RegistrationBoundsError if out of bounds and not `confirm`: they
        are kept, so the operator can add more)."""
        with self._lock:
            appliance, world = list(self.appliance_points), list(self.world_points)
        fit = self._cell.register(
            appliance, world, note="console pointer registration", confirm=confirm
        )
        self.clear()
        return fit.summary()

    def clear(self) -> None:
        with self._lock:
            self.appliance_points.clear()
            self.world_points.clear()


__all__ = ["PointerRegistration", "casing_corners"]
