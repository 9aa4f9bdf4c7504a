"""Conversions between ORM rows and the frozen records; AT JSON goes through sim's file format."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

import numpy as np

from server.storage.errors import StorageError
from server.storage.models import (
    ApplianceRow,
    ATRow,
    ATSetRow,
    ComponentRow,
    ExtractionTrialRow,
    GenerationJobRow,
)
from server.storage.records import (
    ApplianceRecord,
    ATRecord,
    ComponentRecord,
    ExtractionTrial,
    JobRecord,
)
from sim.affordance_template import QUALITY_LEVELS, ATSet
from sim.appliance import Panel
from sim.at_file import AT_FILE_VERSION, set_from_dict, set_to_dict
from sim.errors import ATFileError

# Fields of one AT in `set_to_dict` stored in ATRow columns of the same name ("id" -> at_key).
AT_FIELDS = (
    "trial_index",
    "object_T_palm",
    "actuation",
    "joint_positions",
    "points",
    "contact_links",
    "surrounding_links",
    "caging",
    "d_h",
    "d_h_normalized",
    "color",
    "quality",
    "contact_actuation",
    "target_joint_positions",
    "fingers_without_contact",
    "approach",
    "validation",
    "robustness",
)


def aware(moment: datetime | None) -> datetime | None:
    """Timestamps are UTC; SQLite returns them without a zone."""
    if moment is None or moment.tzinfo is not None:
        return moment
    return moment.replace(tzinfo=UTC)


def _required(moment: datetime | None) -> datetime:
    value = aware(moment)
    assert value is not None
    return value


def panel_to_json(panel: Panel) -> dict[str, Any]:
    return {
        "name": panel.name,
        "size": list(panel.size),
        "appliance_T_panel": np.asarray(panel.appliance_T_panel).tolist(),
    }


def appliance_record(row: ApplianceRow) -> ApplianceRecord:
    panels = tuple(
        Panel(
            name=str(p["name"]),
            size=(float(p["size"][0]), float(p["size"][1]), float(p["size"][2])),
            appliance_T_panel=np.asarray(p["appliance_T_panel"], dtype=np.float64),
        )
        for p in row.panels
    )
    return ApplianceRecord(
        id=row.id,
        name=row.name,
        description=row.description,
        source_path=row.source_path,
        panels=panels,
        created_at=_required(row.created_at),
    )


def component_record(row: ComponentRow) -> ComponentRecord:
    return ComponentRecord(
        id=row.id,
        appliance_id=row.appliance_id,
        name=row.name,
        description=row.description,
        mesh_file=row.mesh_file,
        mesh_sha256=row.mesh_sha256,
        mesh_units=row.mesh_units,
        mass=row.mass,
        com_object=np.asarray(row.com, dtype=np.float64),
        appliance_T_object=np.asarray(row.pose, dtype=np.float64),
        extraction_direction=np.asarray(row.extraction_direction, dtype=np.float64),
        source=row.source,
        created_at=_required(row.created_at),
    )


def job_record(row: GenerationJobRow) -> JobRecord:
    return JobRecord(
        id=row.id,
        component_id=row.component_id,
        status=row.status,
        trials_done=row.trials_done,
        trials_total=row.trials_total,
        caging_so_far=row.caging_so_far,
        first_at_visible_at=aware(row.first_at_visible_at),
        message=row.message,
        created_at=_required(row.created_at),
        started_at=aware(row.started_at),
        finished_at=aware(row.finished_at),
        owner=row.owner,
        heartbeat_at=aware(row.heartbeat_at),
    )


def trial_record(row: ExtractionTrialRow) -> ExtractionTrial:
    return ExtractionTrial(
        id=row.id,
        at_id=row.at_id,
        success=row.success,
        note=row.note,
        created_at=_required(row.created_at),
    )


def set_row_and_at_rows(
    component_id: int, job_id: int | None, at_set: ATSet
) -> tuple[ATSetRow, list[dict[str, Any]]]:
    """The set's row and one dict of ATRow column values per AT (in rank order)."""
    data = set_to_dict(at_set)
    set_row = ATSetRow(
        component_id=component_id,
        job_id=job_id,
        component_name=data["component"],
        appliance_name=data["appliance"],
        seed=data["seed"],
        hand_model=data["hand_model"],
        com_object=data["com_object"],
        mesh_sha256=data["mesh_sha256"],
        stats=data["stats"],
        parameters=data["parameters"],
        not_holding=data["not_holding"],
        format_version=AT_FILE_VERSION,
    )
    at_values = [
        {"at_key": at["id"], "rank": rank, **{name: at[name] for name in AT_FIELDS}}
        for rank, at in enumerate(data["ats"])
    ]
    return set_row, at_values


def _at_dict(row: ATRow) -> dict[str, Any]:
    return {"id": row.at_key, **{name: getattr(row, name) for name in AT_FIELDS}}


def at_set_from_rows(set_row: ATSetRow, at_rows: list[ATRow]) -> ATSet:
    """Rebuild (and validate) the sim ATSet of a stored set; `at_rows` in rank order."""
    data = {
        "component": set_row.component_name,
        "appliance": set_row.appliance_name,
        "hand_model": set_row.hand_model,
        "com_object": set_row.com_object,
        "mesh_sha256": set_row.mesh_sha256,
        "seed": set_row.seed,
        "parameters": set_row.parameters,
        "stats": set_row.stats,
        "ats": [_at_dict(row) for row in at_rows],
        "not_holding": set_row.not_holding or [],
    }
    try:
        return set_from_dict(data, where=f"at_sets[{set_row.id}]")
    except ATFileError as e:
        raise StorageError(f"stored AT set {set_row.id} is invalid: {e}") from e


def at_record(row: ATRow, component_id: int) -> ATRecord:
    """One stored AT (validated by the same reader as a whole set)."""
    data = {
        "component": "",
        "hand_model": "",
        "com_object": [0.0, 0.0, 0.0],
        "mesh_sha256": "",
        "seed": 0,
        "stats": _EMPTY_STATS,
        "ats": [_at_dict(row)],
    }
    try:
        template = set_from_dict(data, where=f"ats[{row.id}]").templates[0]
    except ATFileError as e:
        raise StorageError(f"stored AT {row.id} is invalid: {e}") from e
    return ATRecord(
        id=row.id,
        at_set_id=row.at_set_id,
        component_id=component_id,
        rank=row.rank,
        template=template,
    )


_EMPTY_STATS: dict[str, Any] = {
    "samples_drawn": 0,
    "rejected_precheck": {},
    "trials_run": 0,
    "caging_trials": 0,
    "wall_time_s": 0.0,
    "region_time_s": 0.0,
    "time_to_first_caging_s": None,
    "region_candidates": 0,
    "region_entries": 0,
    "max_penetration_m": 0.0,
    "workers": 1,
    "validation": {
        "candidates": 0,
        "extracted": 0,
        "time_s": 0.0,
        "spearman_d_h_robustness": None,
        "table_i": {level: {"attempts": 0, "extracted": 0} for level in QUALITY_LEVELS},
        "verdict": "",
    },
}
