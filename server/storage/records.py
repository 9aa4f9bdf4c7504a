"""Frozen values the Store returns (not ORM objects): appliances, components, ATs, jobs, trials."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

import numpy as np
from numpy.typing import NDArray

from sim.affordance_template import AffordanceTemplate, ATSet
from sim.appliance import Panel


@dataclass(frozen=True)
class ApplianceRecord:
    """A registered appliance; `panels` are its housing boxes in the appliance frame."""

    id: int
    name: str
    description: str
    source_path: str
    panels: tuple[Panel, ...]
    created_at: datetime


@dataclass(frozen=True)
class ComponentRecord:
    """A component. `mesh_file` is relative to the data dir (`meshes/<uuid>.stl`), in
    `mesh_units`; `com_object` (3,) m in the object frame; `appliance_T_object` 4x4 (identity if
    free-standing); `extraction_direction` (3,) unit vector in the appliance frame; mass in kg;
    `source` is 'shipped' or 'upload'."""

    id: int
    appliance_id: int | None
    name: str
    description: str
    mesh_file: str
    mesh_sha256: str
    mesh_units: str
    mass: float
    com_object: NDArray[np.float64]
    appliance_T_object: NDArray[np.float64]
    extraction_direction: NDArray[np.float64]
    source: str
    created_at: datetime


@dataclass(frozen=True)
class ATRecord:
    """A stored AT: `id` is the database id (what locks and trials refer to), `template.id` the
    AT key ("C-000123", unique within its set), `rank` its position in the set (by d_h)."""

    id: int
    at_set_id: int
    component_id: int
    rank: int
    template: AffordanceTemplate


@dataclass(frozen=True)
class ATSetRecord:
    """A stored AT set; `at_ids[i]` is the database id of `at_set.templates[i]`."""

    id: int
    component_id: int
    job_id: int | None
    created_at: datetime
    at_set: ATSet
    at_ids: tuple[int, ...]


@dataclass(frozen=True)
class JobRecord:
    """A generation job. `status` is queued, running, done or failed; `message` says why it failed
    (or a summary when done); `first_at_visible_at` is when its first ATs were shown in the
    consoles (its first preview with ATs, else its final set if that has any; None: never)."""

    id: int
    component_id: int
    status: str
    trials_done: int
    trials_total: int
    caging_so_far: int
    first_at_visible_at: datetime | None
    message: str
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    owner: str | None = None  # the console that runs it (server/jobs/runner.py's job_owner)
    heartbeat_at: datetime | None = None  # when that console last said it still runs it


@dataclass(frozen=True)
class TargetLock:
    """The target lock; every field is None when no AT is locked."""

    at_id: int | None
    at_key: str | None
    component_id: int | None
    locked_at: datetime | None
    locked_by: str | None


@dataclass(frozen=True)
class ExtractionTrial:
    id: int
    at_id: int
    success: bool
    note: str
    created_at: datetime


@dataclass(frozen=True)
class SuccessRate:
    """Extraction attempts and successes; `rate` in [0, 1], None without attempts."""

    count: int
    successes: int
    rate: float | None


@dataclass(frozen=True)
class ATSuccessRate:
    at_id: int
    at_key: str
    component_id: int
    quality: str
    d_h: float
    result: SuccessRate


@dataclass(frozen=True)
class SuccessRates:
    """Table I of the paper: per AT (ATs with attempts, by database id) and per quality level
    (every level of `sim.affordance_template.QUALITY_LEVELS`, in that order)."""

    per_at: tuple[ATSuccessRate, ...]
    per_quality: dict[str, SuccessRate]
