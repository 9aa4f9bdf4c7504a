"""The console's Store: typed, thread-safe access to appliances, ATs, jobs, the lock and trials."""

from __future__ import annotations

import logging
import shutil
import uuid
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from server.storage import convert
from server.storage.base import MESH_DIR, checked_matrix, file_sha256, idempotent_read
from server.storage.errors import StorageError
from server.storage.job_queries import JobQueries
from server.storage.lock_trial_queries import LockAndTrialQueries
from server.storage.models import (
    ApplianceRow,
    ATRow,
    ATSetRow,
    ComponentRow,
    GenerationJobRow,
    utc_now,
)
from server.storage.records import (
    ApplianceRecord,
    ATRecord,
    ATSetRecord,
    ComponentRecord,
)
from sim import appliance as appliance_file
from sim.affordance_template import ATSet
from sim.at_file import AT_FILE_VERSION

if TYPE_CHECKING:
    pass

logger = logging.getLogger(__name__)


class Store(JobQueries, LockAndTrialQueries):
    """All persistent state of the console: appliances, components and ATs here; jobs, the lock
    and trials from the query classes it is built of (see server/storage/base.py)."""

    # --- appliances and components -----------------------------------------------------------
    def mesh_path(self, component: ComponentRecord) -> Path:
        """Absolute path of a component's mesh file."""
        return self.data_dir / component.mesh_file

    def _copy_mesh(self, source: Path | bytes, suffix: str) -> tuple[str, str]:
        name = f"{MESH_DIR}/{uuid.uuid4().hex}{suffix.lower()}"
        target = self.data_dir / name
        if isinstance(source, bytes):
            target.write_bytes(source)
        else:
            try:
                shutil.copyfile(source, target)
            except OSError as e:
                raise StorageError(f"cannot copy mesh {source} into {target.parent}: {e}") from e
        return name, file_sha256(target)

    def add_appliance_from_file(self, path: str | Path) -> ApplianceRecord:
        """Register an appliance YAML (shipped) and copy its component meshes into the data dir.

        Raises AssetError for a malformed file, StorageError if the name is already registered.
        """
        path = Path(path)
        data = appliance_file.load(path)
        copied: list[Path] = []
        try:
            with self._transaction() as session:
                if session.scalar(select(ApplianceRow).where(ApplianceRow.name == data.name)):
                    raise StorageError(f"appliance {data.name!r} is already registered")
                row = ApplianceRow(
                    name=data.name,
                    description=data.description,
                    source_path=str(path.resolve()),
                    panels=[convert.panel_to_json(p) for p in data.panels],
                )
                session.add(row)
                session.flush()
                for c in data.components:
                    mesh_file, sha = self._copy_mesh(c.mesh_path, c.mesh_path.suffix)
                    copied.append(self.data_dir / mesh_file)
                    session.add(
                        ComponentRow(
                            appliance_id=row.id, name=c.name, description=c.description,
                            mesh_file=mesh_file, mesh_sha256=sha, mesh_units="m", mass=c.mass,
                            com=c.com_object.tolist(), pose=c.appliance_T_object.tolist(),
                            extraction_direction=c.extraction_direction.tolist(),
                            source="shipped",
                        )
                    )  # fmt: skip
                session.flush()
                record = convert.appliance_record(row)
        except IntegrityError as e:  # another console registered it at the same moment
            for file in copied:
                file.unlink(missing_ok=True)
            raise StorageError(f"appliance {data.name!r} is already registered") from e
        except BaseException:
            for file in copied:
                file.unlink(missing_ok=True)
            raise
        logger.info("registered appliance %s (%d components)", data.name, len(data.components))
        return record

    @idempotent_read
    def list_appliances(self) -> list[ApplianceRecord]:
        with self._transaction() as session:
            rows = session.scalars(select(ApplianceRow).order_by(ApplianceRow.id))
            return [convert.appliance_record(r) for r in rows]

    @idempotent_read
    def get_appliance(self, appliance_id: int) -> ApplianceRecord:
        with self._transaction() as session:
            return convert.appliance_record(self._get(session, ApplianceRow, appliance_id))

    @idempotent_read
    def list_components(self, appliance_id: int | None = None) -> list[ComponentRecord]:
        """All components (or those of one appliance), oldest first."""
        query = select(ComponentRow).order_by(ComponentRow.id)
        if appliance_id is not None:
            query = query.where(ComponentRow.appliance_id == appliance_id)
        with self._transaction() as session:
            return [convert.component_record(r) for r in session.scalars(query)]

    @idempotent_read
    def get_component(self, component_id: int) -> ComponentRecord:
        with self._transaction() as session:
            return convert.component_record(self._get(session, ComponentRow, component_id))

    def add_uploaded_component(
        self,
        name: str,
        mesh: Path | bytes,
        mass: float,
        *,
        mesh_suffix: str = ".stl",
        mesh_units: str = "m",
        com_object: ArrayLike | None = None,
        appliance_id: int | None = None,
        appliance_T_object: ArrayLike | None = None,
        extraction_direction: ArrayLike = (0.0, 0.0, 1.0),
        description: str = "",
    ) -> ComponentRecord:
        """Store an uploaded (already validated) mesh file or its bytes and register it.

        `com_object` (3,) m in the object frame (None = computed from the mesh);
        `appliance_T_object` 4x4 placement in `appliance_id` (identity when free-standing);
        `extraction_direction` (3,) in the appliance frame, normalised here; mass in kg.
        """
        if not name.strip():
            raise StorageError("component name must not be empty")
        if not (np.isfinite(mass) and mass > 0):
            raise StorageError(f"mass must be a finite number > 0 kg, got {mass}")
        pose = checked_matrix(
            np.eye(4) if appliance_T_object is None else appliance_T_object,
            (4, 4),
            "appliance_T_object",
        )
        direction = np.asarray(checked_matrix(extraction_direction, (3,), "extraction_direction"))
        if np.linalg.norm(direction) < 1e-9:
            raise StorageError("extraction_direction must not be the zero vector")
        suffix = mesh.suffix if isinstance(mesh, Path) else mesh_suffix
        mesh_file, sha = self._copy_mesh(mesh, suffix)
        try:
            if com_object is None:
                from sim.component_mesh import load_component_mesh, mesh_center_of_mass

                loaded = load_component_mesh(self.data_dir / mesh_file, mesh_units)
                com_object = mesh_center_of_mass(loaded)
            com = checked_matrix(com_object, (3,), "com_object")
            with self._transaction() as session:
                if appliance_id is not None:
                    self._get(session, ApplianceRow, appliance_id)
                row = ComponentRow(
                    appliance_id=appliance_id, name=name.strip(), description=description,
                    mesh_file=mesh_file, mesh_sha256=sha, mesh_units=mesh_units, mass=float(mass),
                    com=com, pose=pose,
                    extraction_direction=(direction / np.linalg.norm(direction)).tolist(),
                    source="upload",
                )  # fmt: skip
                session.add(row)
                session.flush()
                record = convert.component_record(row)
        except BaseException:
            (self.data_dir / mesh_file).unlink(missing_ok=True)
            raise
        logger.info("registered uploaded component %s (id %d)", record.name, record.id)
        return record

    # --- AT sets -----------------------------------------------------------------------------
    def save_at_set(self, component_id: int, job_id: int | None, at_set: ATSet) -> ATSetRecord:
        """Store a generated set in one transaction: all its ATs or none."""
        set_row, at_values = convert.set_row_and_at_rows(component_id, job_id, at_set)
        with self._transaction() as session:
            self._get(session, ComponentRow, component_id)
            session.add(set_row)
            session.flush()
            at_rows = []
            for values in at_values:
                at_rows.append(_add_at_row(session, set_row.id, values))
            record = ATSetRecord(
                id=set_row.id,
                component_id=component_id,
                job_id=job_id,
                created_at=convert.aware(set_row.created_at) or utc_now(),
                at_set=at_set,
                at_ids=tuple(r.id for r in at_rows),
            )
        logger.info("saved %d ATs of component %d", len(at_rows), component_id)
        return record

    @idempotent_read
    def job_ats_count(self, job_id: int) -> int:
        """How many ATs the sets stored by job `job_id` hold (0 if it stored none)."""
        with self._transaction() as session:
            self._get(session, GenerationJobRow, job_id)
            count = session.scalar(
                select(func.count(ATRow.id))
                .join(ATSetRow, ATRow.at_set_id == ATSetRow.id)
                .where(ATSetRow.job_id == job_id)
            )
            return int(count or 0)

    @idempotent_read
    def latest_at_set_record(self, component_id: int) -> ATSetRecord | None:
        """The newest stored set of a component with the database ids of its ATs, or None."""
        with self._transaction() as session:
            self._get(session, ComponentRow, component_id)
            set_row = session.scalar(
                select(ATSetRow)
                .where(ATSetRow.component_id == component_id)
                .where(ATSetRow.format_version == AT_FILE_VERSION)
                .order_by(ATSetRow.id.desc())
                .limit(1)
            )
            if set_row is None:
                return None
            at_rows = list(
                session.scalars(
                    select(ATRow).where(ATRow.at_set_id == set_row.id).order_by(ATRow.rank)
                )
            )
            return ATSetRecord(
                id=set_row.id,
                component_id=component_id,
                job_id=set_row.job_id,
                created_at=convert.aware(set_row.created_at) or utc_now(),
                at_set=convert.at_set_from_rows(set_row, at_rows),
                at_ids=tuple(r.id for r in at_rows),
            )

    @idempotent_read
    def has_at_set(self, component_id: int) -> bool:
        """Whether any AT set (even an empty one) of the current format is stored for it."""
        with self._transaction() as session:
            query = (
                select(ATSetRow.id)
                .where(ATSetRow.component_id == component_id)
                .where(ATSetRow.format_version == AT_FILE_VERSION)
                .limit(1)
            )
            return session.scalar(query) is not None

    @idempotent_read
    def latest_at_set_time(self, component_id: int) -> datetime | None:
        """When the newest set of the current format of a component was stored (None if none),
        without loading the set."""
        with self._transaction() as session:
            stored = session.scalar(
                select(ATSetRow.created_at)
                .where(ATSetRow.component_id == component_id)
                .where(ATSetRow.format_version == AT_FILE_VERSION)
                .order_by(ATSetRow.id.desc())
                .limit(1)
            )
            return None if stored is None else convert.aware(stored) or utc_now()

    def latest_at_set(self, component_id: int) -> ATSet | None:
        """The newest stored set of a component as the sim ATSet, or None."""
        record = self.latest_at_set_record(component_id)
        return None if record is None else record.at_set

    def latest_ats(self, component_id: int) -> list[ATRecord]:
        """The ATs of the component's newest set (rank order), with their database ids."""
        record = self.latest_at_set_record(component_id)
        if record is None:
            return []
        return [
            ATRecord(
                id=at_id,
                at_set_id=record.id,
                component_id=component_id,
                rank=rank,
                template=template,
            )  # fmt: skip
            for rank, (at_id, template) in enumerate(
                zip(record.at_ids, record.at_set.templates, strict=True)
            )
        ]

    @idempotent_read
    def get_at(self, at_id: int) -> ATRecord:
        with self._transaction() as session:
            row = self._get(session, ATRow, at_id)
            set_row = self._get(session, ATSetRow, row.at_set_id)
            return convert.at_record(row, set_row.component_id)


def _add_at_row(session: Session, at_set_id: int, values: dict[str, Any]) -> ATRow:
    row = ATRow(at_set_id=at_set_id, **values)
    session.add(row)
    session.flush()
    return row
