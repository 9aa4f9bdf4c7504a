"""The console's Store: typed, thread-safe access to appliances, ATs, jobs, the lock and trials."""

from __future__ import annotations

import hashlib
import logging
import shutil
import uuid
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike
from sqlalchemy import func, select, update
from sqlalchemy.orm import Session, sessionmaker

from server.storage import convert, trials
from server.storage.engine import make_engine
from server.storage.errors import NotFoundError, StorageError
from server.storage.models import (
    LOCK_ROW_ID,
    ApplianceRow,
    ATRow,
    ATSetRow,
    ComponentRow,
    ExtractionTrialRow,
    GenerationJobRow,
    TargetLockRow,
    utc_now,
)
from server.storage.records import (
    ApplianceRecord,
    ATRecord,
    ATSetRecord,
    ComponentRecord,
    ExtractionTrial,
    JobRecord,
    SuccessRates,
    TargetLock,
)
from server.storage.schema import migrate
from sim import appliance as appliance_file
from sim.affordance_template import ATSet
from sim.at_file import AT_FILE_VERSION

if TYPE_CHECKING:
    from server.settings import Settings

logger = logging.getLogger(__name__)

MESH_DIR = "meshes"
ACTIVE_STATUSES = ("queued", "running")


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with path.open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _matrix(value: ArrayLike, shape: tuple[int, ...], what: str) -> list[Any]:
    array = np.asarray(value, dtype=np.float64)
    if array.shape != shape or not np.all(np.isfinite(array)):
        raise StorageError(f"{what} must be finite numbers of shape {shape}, got {array.shape}")
    return array.tolist()


class Store:
    """All persistent state of the console. Every method runs in its own short transaction, so
    one Store can be shared by request handlers and the job thread."""

    def __init__(self, database_url: str, data_dir: str | Path) -> None:
        self.data_dir = Path(data_dir)
        (self.data_dir / MESH_DIR).mkdir(parents=True, exist_ok=True)
        self.engine = make_engine(database_url)
        self.schema_version = migrate(self.engine)
        self._sessions = sessionmaker(self.engine, expire_on_commit=False)
        logger.info("store open: %s (schema v%d)", self.engine.url, self.schema_version)

    @classmethod
    def from_settings(cls, settings: Settings) -> Store:
        """From `server.settings.Settings` (database_url, data_dir)."""
        return cls(settings.database_url, settings.data_dir)

    def close(self) -> None:
        self.engine.dispose()

    @contextmanager
    def _transaction(self) -> Iterator[Session]:
        with self._sessions.begin() as session:
            yield session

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
        except BaseException:
            for file in copied:
                file.unlink(missing_ok=True)
            raise
        logger.info("registered appliance %s (%d components)", data.name, len(data.components))
        return record

    def list_appliances(self) -> list[ApplianceRecord]:
        with self._transaction() as session:
            rows = session.scalars(select(ApplianceRow).order_by(ApplianceRow.id))
            return [convert.appliance_record(r) for r in rows]

    def get_appliance(self, appliance_id: int) -> ApplianceRecord:
        with self._transaction() as session:
            return convert.appliance_record(self._get(session, ApplianceRow, appliance_id))

    def list_components(self, appliance_id: int | None = None) -> list[ComponentRecord]:
        """All components (or those of one appliance), oldest first."""
        query = select(ComponentRow).order_by(ComponentRow.id)
        if appliance_id is not None:
            query = query.where(ComponentRow.appliance_id == appliance_id)
        with self._transaction() as session:
            return [convert.component_record(r) for r in session.scalars(query)]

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
        pose = _matrix(np.eye(4) if appliance_T_object is None else appliance_T_object, (4, 4),
                       "appliance_T_object")  # fmt: skip
        direction = np.asarray(_matrix(extraction_direction, (3,), "extraction_direction"))
        if np.linalg.norm(direction) < 1e-9:
            raise StorageError("extraction_direction must not be the zero vector")
        suffix = mesh.suffix if isinstance(mesh, Path) else mesh_suffix
        mesh_file, sha = self._copy_mesh(mesh, suffix)
        try:
            if com_object is None:
                from sim.component_mesh import load_component_mesh, mesh_center_of_mass

                loaded = load_component_mesh(self.data_dir / mesh_file, mesh_units)
                com_object = mesh_center_of_mass(loaded)
            com = _matrix(com_object, (3,), "com_object")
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

    def get_at(self, at_id: int) -> ATRecord:
        with self._transaction() as session:
            row = self._get(session, ATRow, at_id)
            set_row = self._get(session, ATSetRow, row.at_set_id)
            return convert.at_record(row, set_row.component_id)

    # --- generation jobs ---------------------------------------------------------------------
    def create_job(self, component_id: int, trials_total: int) -> JobRecord:
        with self._transaction() as session:
            self._get(session, ComponentRow, component_id)
            row = GenerationJobRow(
                component_id=component_id, status="queued", trials_total=trials_total
            )
            session.add(row)
            session.flush()
            return convert.job_record(row)

    def start_job(self, job_id: int) -> JobRecord:
        return self._update_job(job_id, status="running", started_at=utc_now())

    def update_job_progress(
        self, job_id: int, trials_done: int, trials_total: int, caging_so_far: int
    ) -> JobRecord:
        """Record progress; the first call with caging trials sets `first_at_visible_at`."""
        with self._transaction() as session:
            row = self._get(session, GenerationJobRow, job_id)
            row.trials_done, row.trials_total = trials_done, trials_total
            row.caging_so_far = caging_so_far
            if caging_so_far > 0 and row.first_at_visible_at is None:
                row.first_at_visible_at = utc_now()
            session.flush()
            return convert.job_record(row)

    def finish_job(self, job_id: int, message: str = "") -> JobRecord:
        return self._update_job(job_id, status="done", message=message, finished_at=utc_now())

    def fail_job(self, job_id: int, message: str) -> JobRecord:
        return self._update_job(job_id, status="failed", message=message, finished_at=utc_now())

    def _update_job(self, job_id: int, **values: Any) -> JobRecord:
        with self._transaction() as session:
            row = self._get(session, GenerationJobRow, job_id)
            for key, value in values.items():
                setattr(row, key, value)
            session.flush()
            return convert.job_record(row)

    def get_job(self, job_id: int) -> JobRecord:
        with self._transaction() as session:
            return convert.job_record(self._get(session, GenerationJobRow, job_id))

    def list_jobs(
        self,
        component_id: int | None = None,
        statuses: Sequence[str] | None = None,
        limit: int | None = None,
    ) -> list[JobRecord]:
        """Jobs, newest first, optionally of one component and/or with the given statuses."""
        query = select(GenerationJobRow).order_by(GenerationJobRow.id.desc()).limit(limit)
        if component_id is not None:
            query = query.where(GenerationJobRow.component_id == component_id)
        if statuses is not None:
            query = query.where(GenerationJobRow.status.in_(list(statuses)))
        with self._transaction() as session:
            return [convert.job_record(r) for r in session.scalars(query)]

    def mark_interrupted_jobs_failed(
        self, message: str = "interrupted: the server stopped before the job finished"
    ) -> list[int]:
        """Mark jobs left queued or running (by a crash or a stop) as failed; returns their ids.

        Their ATs were never half-written: a set is saved in one transaction.
        """
        with self._transaction() as session:
            ids = list(
                session.scalars(
                    select(GenerationJobRow.id).where(GenerationJobRow.status.in_(ACTIVE_STATUSES))
                )
            )
            if ids:
                session.execute(
                    update(GenerationJobRow)
                    .where(GenerationJobRow.id.in_(ids))
                    .values(status="failed", message=message, finished_at=utc_now())
                )
        if ids:
            logger.warning("marked interrupted generation jobs %s as failed", ids)
        return ids

    # --- target lock -------------------------------------------------------------------------
    def get_lock(self) -> TargetLock:
        with self._transaction() as session:
            return self._lock(session)

    def set_lock(self, at_id: int | None, by: str) -> TargetLock:
        """Lock the AT `at_id` as the target (None releases the lock); `by` names who did it."""
        with self._transaction() as session:
            if at_id is not None:
                self._get(session, ATRow, at_id)
            row = session.get(TargetLockRow, LOCK_ROW_ID)
            if row is None:
                row = TargetLockRow(id=LOCK_ROW_ID)
                session.add(row)
            row.at_id = at_id
            row.locked_at = None if at_id is None else utc_now()
            row.locked_by = by
            session.flush()
            return self._lock(session)

    def _lock(self, session: Session) -> TargetLock:
        row = session.get(TargetLockRow, LOCK_ROW_ID)
        if row is None or row.at_id is None:
            return TargetLock(None, None, None, None, None)
        at_row = self._get(session, ATRow, row.at_id)
        set_row = self._get(session, ATSetRow, at_row.at_set_id)
        return TargetLock(
            at_id=row.at_id,
            at_key=at_row.at_key,
            component_id=set_row.component_id,
            locked_at=convert.aware(row.locked_at),
            locked_by=row.locked_by,
        )

    # --- extraction trials -------------------------------------------------------------------
    def add_extraction_trial(self, at_id: int, success: bool, note: str = "") -> ExtractionTrial:
        with self._transaction() as session:
            self._get(session, ATRow, at_id)
            row = ExtractionTrialRow(at_id=at_id, success=bool(success), note=note)
            session.add(row)
            session.flush()
            return convert.trial_record(row)

    def list_extraction_trials(self, at_id: int | None = None) -> list[ExtractionTrial]:
        query = select(ExtractionTrialRow).order_by(ExtractionTrialRow.id)
        if at_id is not None:
            query = query.where(ExtractionTrialRow.at_id == at_id)
        with self._transaction() as session:
            return [convert.trial_record(r) for r in session.scalars(query)]

    def _trial_lines(self, component_id: int | None) -> list[trials.TrialLine]:
        with self._transaction() as session:
            rows = session.execute(trials.trial_lines_query(component_id))
            return [trials.trial_line(*row) for row in rows]

    def success_rates(self, component_id: int | None = None) -> SuccessRates:
        """Extraction success per AT and per quality level (the paper's Table I), of all
        components or of one."""
        return trials.success_rates(self._trial_lines(component_id))

    def export_trials_csv(self, component_id: int | None = None) -> str:
        """Every extraction trial with its AT as CSV (header `trials.CSV_COLUMNS`)."""
        return trials.trials_csv(self._trial_lines(component_id))

    # --- helpers -----------------------------------------------------------------------------
    @staticmethod
    def _get(session: Session, model: type[Any], row_id: int) -> Any:
        row = session.get(model, row_id)
        if row is None:
            raise NotFoundError(f"no {model.__tablename__} row with id {row_id}")
        return row


def _add_at_row(session: Session, at_set_id: int, values: dict[str, Any]) -> ATRow:
    row = ATRow(at_set_id=at_set_id, **values)
    session.add(row)
    session.flush()
    return row
