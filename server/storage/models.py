"""SQLAlchemy ORM tables of the console database (portable: SQLite by default, PostgreSQL works)."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column

JOB_STATUSES = ("queued", "running", "done", "failed")
COMPONENT_SOURCES = ("shipped", "upload")
LOCK_ROW_ID = 1


def utc_now() -> datetime:
    return datetime.now(UTC)


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON}


class ApplianceRow(Base):
    """An appliance: its housing panels (JSON list of {name, size, appliance_T_panel})."""

    __tablename__ = "appliances"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    description: Mapped[str] = mapped_column(Text, default="")
    source_path: Mapped[str] = mapped_column(Text, default="")
    panels: Mapped[list[Any]] = mapped_column(JSON)
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)


class ComponentRow(Base):
    """A component mesh (file relative to the data dir) and where it sits in its appliance.

    `appliance_id` is null for a free-standing mesh; `pose` is then the identity.
    """

    __tablename__ = "components"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    appliance_id: Mapped[int | None] = mapped_column(
        ForeignKey("appliances.id", ondelete="CASCADE"), nullable=True, index=True
    )
    name: Mapped[str] = mapped_column(String(200))
    description: Mapped[str] = mapped_column(Text, default="")
    mesh_file: Mapped[str] = mapped_column(String(500))
    mesh_sha256: Mapped[str] = mapped_column(String(64))
    mesh_units: Mapped[str] = mapped_column(String(8), default="m")
    mass: Mapped[float] = mapped_column(Float)
    com: Mapped[list[Any]] = mapped_column(JSON)
    pose: Mapped[list[Any]] = mapped_column(JSON)
    extraction_direction: Mapped[list[Any]] = mapped_column(JSON)
    source: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)


class GenerationJobRow(Base):
    __tablename__ = "generation_jobs"
    # Schema 5: a component's jobs newest first, a page at a time.
    __table_args__ = (Index("ix_generation_jobs_component_id_id", "component_id", "id"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    component_id: Mapped[int] = mapped_column(
        ForeignKey("components.id", ondelete="CASCADE"), index=True
    )
    status: Mapped[str] = mapped_column(String(16), default="queued", index=True)
    trials_done: Mapped[int] = mapped_column(Integer, default=0)
    trials_total: Mapped[int] = mapped_column(Integer, default=0)
    caging_so_far: Mapped[int] = mapped_column(Integer, default=0)
    first_at_visible_at: Mapped[datetime | None] = mapped_column(
        DateTime(timezone=True), nullable=True
    )
    message: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    started_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    # Schema 5: the console that queued and runs it (server/jobs/runner.py's job_owner; null: from
    # before, or any) and when that console last said it still runs it.
    owner: Mapped[str | None] = mapped_column(String(500), nullable=True, index=True)
    heartbeat_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class ATSetRow(Base):
    """One generated set; with its ATs it holds everything `sim.affordance_template.ATSet` has."""

    __tablename__ = "at_sets"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    component_id: Mapped[int] = mapped_column(
        ForeignKey("components.id", ondelete="CASCADE"), index=True
    )
    job_id: Mapped[int | None] = mapped_column(
        ForeignKey("generation_jobs.id", ondelete="SET NULL"), nullable=True
    )
    component_name: Mapped[str] = mapped_column(String(200))
    appliance_name: Mapped[str | None] = mapped_column(String(200), nullable=True)
    seed: Mapped[int] = mapped_column(Integer)
    hand_model: Mapped[str] = mapped_column(String(200))
    com_object: Mapped[list[Any]] = mapped_column(JSON)
    mesh_sha256: Mapped[str] = mapped_column(String(64))
    stats: Mapped[dict[str, Any]] = mapped_column(JSON)
    parameters: Mapped[dict[str, Any]] = mapped_column(JSON)
    # A set without ATs: its best caging grasps that did not hold (AT dicts, shown on request).
    not_holding: Mapped[list[Any] | None] = mapped_column(JSON, nullable=True)
    # The AT file format version its ATs follow; only sets of the current version are offered.
    format_version: Mapped[int] = mapped_column(Integer, default=1, server_default="1")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)


class ATRow(Base):
    """One Affordance Template; JSON fields as written by `sim.affordance_template.set_to_dict`."""

    __tablename__ = "ats"
    __table_args__ = (UniqueConstraint("at_set_id", "at_key"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    at_set_id: Mapped[int] = mapped_column(ForeignKey("at_sets.id", ondelete="CASCADE"), index=True)
    at_key: Mapped[str] = mapped_column(String(64))
    rank: Mapped[int] = mapped_column(Integer)
    trial_index: Mapped[int] = mapped_column(Integer)
    object_T_palm: Mapped[list[Any]] = mapped_column(JSON)
    actuation: Mapped[list[Any]] = mapped_column(JSON)
    joint_positions: Mapped[dict[str, Any]] = mapped_column(JSON)
    points: Mapped[list[Any]] = mapped_column(JSON)
    contact_links: Mapped[list[Any]] = mapped_column(JSON)
    surrounding_links: Mapped[list[Any]] = mapped_column(JSON)
    caging: Mapped[bool] = mapped_column(Boolean)
    d_h: Mapped[float] = mapped_column(Float)
    d_h_normalized: Mapped[float] = mapped_column(Float)
    color: Mapped[list[Any]] = mapped_column(JSON)
    quality: Mapped[str] = mapped_column(String(16))
    # Format version 2 (nullable: rows of version 1 sets predate them).
    contact_actuation: Mapped[list[Any] | None] = mapped_column(JSON, nullable=True)
    target_joint_positions: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    fingers_without_contact: Mapped[list[Any] | None] = mapped_column(JSON, nullable=True)
    approach: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    validation: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    robustness: Mapped[float | None] = mapped_column(Float, nullable=True)
    # Schema 3: whether the arm reaches it in a cell (mapping.reachability.Reachability JSON
    # plus the "cell_key" it was computed for); null until computed.
    reachability: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)


class TargetLockRow(Base):
    """The single target lock (row id 1): the locked AT or null."""

    __tablename__ = "target_lock"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    at_id: Mapped[int | None] = mapped_column(
        ForeignKey("ats.id", ondelete="SET NULL"), nullable=True
    )
    locked_at: Mapped[datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    locked_by: Mapped[str | None] = mapped_column(String(200), nullable=True)


class CellRegistrationRow(Base):
    """A registration of the appliance in a cell: the fitted world_T_appliance (4x4 nested
    list), the point pairs it came from (N x 3 lists, m) and their residuals (m)."""

    __tablename__ = "cell_registrations"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    cell_name: Mapped[str] = mapped_column(String(200), index=True)
    world_T_appliance: Mapped[list[Any]] = mapped_column(JSON)
    appliance_points: Mapped[list[Any]] = mapped_column(JSON)
    world_points: Mapped[list[Any]] = mapped_column(JSON)
    residuals: Mapped[list[Any]] = mapped_column(JSON)
    note: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)


class ExtractionTrialRow(Base):
    """One physical extraction attempt with an AT and its outcome."""

    __tablename__ = "extraction_trials"
    # Schema 5: an AT's trials newest first, a page at a time.
    __table_args__ = (Index("ix_extraction_trials_at_id_id", "at_id", "id"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    at_id: Mapped[int] = mapped_column(ForeignKey("ats.id", ondelete="CASCADE"), index=True)
    success: Mapped[bool] = mapped_column(Boolean)
    note: Mapped[str] = mapped_column(Text, default="")
    created_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)


class EpisodeRow(Base):
    """One recorded demonstration (schema 4): its files under the data dir (`directory`,
    relative), who drove it, the AT it aimed at, and how it ended. `complete` is false until it
    is closed normally; an episode left open by a crash is closed as incomplete at the next
    start, up to its last complete sample."""

    __tablename__ = "episodes"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    directory: Mapped[str] = mapped_column(String(500), unique=True)
    operator: Mapped[str] = mapped_column(String(200), default="")
    at_id: Mapped[int | None] = mapped_column(
        ForeignKey("ats.id", ondelete="SET NULL"), nullable=True, index=True
    )
    at_key: Mapped[str | None] = mapped_column(String(64), nullable=True)
    component: Mapped[str | None] = mapped_column(String(200), nullable=True)
    trial_id: Mapped[int | None] = mapped_column(
        ForeignKey("extraction_trials.id", ondelete="SET NULL"), nullable=True
    )
    outcome: Mapped[str | None] = mapped_column(String(16), nullable=True)
    note: Mapped[str] = mapped_column(Text, default="")
    samples: Mapped[int] = mapped_column(Integer, default=0)
    frames: Mapped[int] = mapped_column(Integer, default=0)
    duration_s: Mapped[float] = mapped_column(Float, default=0.0)
    counts: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)
    complete: Mapped[bool] = mapped_column(Boolean, default=False)
    started_at: Mapped[datetime] = mapped_column(DateTime(timezone=True), default=utc_now)
    # Indexed (schema 5): the episodes left open are looked up at every start.
    ended_at: Mapped[datetime | None] = mapped_column(
        DateTime(timezone=True), nullable=True, index=True
    )
