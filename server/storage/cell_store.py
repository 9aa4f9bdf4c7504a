"""The cell's stored state: appliance registrations and each AT's reachability in a cell."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray
from sqlalchemy import select

from mapping.arm_kinematics import KinematicsError
from mapping.reachability import Reachability
from server.storage.base import checked_matrix, idempotent_read
from server.storage.errors import StorageError
from server.storage.models import ATRow, CellRegistrationRow
from server.storage.store import Store
from sim.transforms import is_rigid_transform

CELL_KEY = "cell_key"


@dataclass(frozen=True, eq=False)
class CellRegistrationRecord:
    """A stored registration: `world_T_appliance` 4x4; point pairs (N, 3) m; residuals (N,) m."""

    id: int
    cell_name: str
    world_T_appliance: NDArray[np.float64]
    appliance_points: NDArray[np.float64]
    world_points: NDArray[np.float64]
    residuals: NDArray[np.float64]
    note: str
    created_at: datetime


def _record(row: CellRegistrationRow) -> CellRegistrationRecord:
    return CellRegistrationRecord(
        id=row.id,
        cell_name=row.cell_name,
        world_T_appliance=np.asarray(row.world_T_appliance, dtype=np.float64),
        appliance_points=np.asarray(row.appliance_points, dtype=np.float64).reshape(-1, 3),
        world_points=np.asarray(row.world_points, dtype=np.float64).reshape(-1, 3),
        residuals=np.asarray(row.residuals, dtype=np.float64).reshape(-1),
        note=row.note,
        created_at=row.created_at,
    )


class CellStore:
    """Registrations and reachability on top of a Store (same database, own short transactions)."""

    def __init__(self, store: Store) -> None:
        self._store = store

    # --- registrations ------------------------------------------------------------------------
    def save_registration(
        self,
        cell_name: str,
        world_T_appliance: Any,
        appliance_points: Any,
        world_points: Any,
        residuals: Any,
        note: str = "",
    ) -> CellRegistrationRecord:
        """Store a fitted registration; raises StorageError for a non-rigid or non-finite pose."""
        pose = np.asarray(world_T_appliance, dtype=np.float64)
        if pose.shape != (4, 4) or not np.all(np.isfinite(pose)) or not is_rigid_transform(pose):
            raise StorageError("world_T_appliance must be a finite rigid 4x4 transform")
        count = len(np.asarray(residuals).reshape(-1))
        row = CellRegistrationRow(
            cell_name=cell_name,
            world_T_appliance=pose.tolist(),
            appliance_points=checked_matrix(appliance_points, (count, 3), "appliance_points"),
            world_points=checked_matrix(world_points, (count, 3), "world_points"),
            residuals=checked_matrix(residuals, (count,), "residuals"),
            note=note,
        )
        with self._store._transaction() as session:
            session.add(row)
            session.flush()
            return _record(row)

    @idempotent_read
    def latest_registration(self, cell_name: str) -> CellRegistrationRecord | None:
        """The newest registration stored for the cell named `cell_name`, or None."""
        with self._store._transaction() as session:
            row = session.scalars(
                select(CellRegistrationRow)
                .where(CellRegistrationRow.cell_name == cell_name)
                .order_by(CellRegistrationRow.id.desc())
                .limit(1)
            ).first()
            return None if row is None else _record(row)

    # --- reachability -------------------------------------------------------------------------
    def set_reachability(self, at_id: int, cell_key: str, reachability: Reachability) -> None:
        """Store `reachability` of AT `at_id` for the cell `cell_key`."""
        with self._store._transaction() as session:
            row = self._store._get(session, ATRow, at_id)
            row.reachability = reachability.to_json() | {CELL_KEY: cell_key}

    @idempotent_read
    def reachability(self, at_ids: list[int], cell_key: str) -> dict[int, Reachability]:
        """The stored reachability of each of `at_ids` computed for `cell_key` (others are
        left out: not computed yet, or for another cell)."""
        if not at_ids:
            return {}
        with self._store._transaction() as session:
            rows = session.execute(
                select(ATRow.id, ATRow.reachability).where(ATRow.id.in_(at_ids))
            ).all()
        found = {}
        for at_id, data in rows:
            if not isinstance(data, dict) or data.get(CELL_KEY) != cell_key:
                continue
            try:
                found[int(at_id)] = Reachability.from_json(data)
            except KinematicsError as e:
                raise StorageError(f"AT {at_id}: stored reachability unreadable: {e}") from e
        return found


__all__ = ["CellRegistrationRecord", "CellStore"]
