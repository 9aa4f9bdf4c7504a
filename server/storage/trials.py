"""Extraction-trial reports: success rates per AT and per quality level (Table I), CSV export."""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import Select, select

from server.storage.convert import aware
from server.storage.models import ATRow, ATSetRow, ExtractionTrialRow
from server.storage.records import ATSuccessRate, SuccessRate, SuccessRates
from sim.affordance_template import QUALITY_LEVELS

CSV_COLUMNS = (
    "trial_id", "created_at", "at_id", "at_key", "component_id", "component", "quality",
    "d_h", "d_h_normalized", "success", "note",
)  # fmt: skip


@dataclass(frozen=True)
class TrialLine:
    """One extraction trial joined with its AT and component (d_h in m)."""

    trial_id: int
    created_at: datetime | None
    at_id: int
    at_key: str
    component_id: int
    component: str
    quality: str
    d_h: float
    d_h_normalized: float
    success: bool
    note: str


def trial_lines_query(component_id: int | None = None) -> Select:
    """Trials with their AT and set, oldest first; rows feed `trial_line`."""
    query = (
        select(ExtractionTrialRow, ATRow, ATSetRow)
        .join(ATRow, ExtractionTrialRow.at_id == ATRow.id)
        .join(ATSetRow, ATRow.at_set_id == ATSetRow.id)
        .order_by(ExtractionTrialRow.id)
    )
    if component_id is not None:
        query = query.where(ATSetRow.component_id == component_id)
    return query


def trial_line(trial: ExtractionTrialRow, at: ATRow, at_set: ATSetRow) -> TrialLine:
    return TrialLine(
        trial_id=trial.id, created_at=aware(trial.created_at), at_id=at.id, at_key=at.at_key,
        component_id=at_set.component_id, component=at_set.component_name, quality=at.quality,
        d_h=at.d_h, d_h_normalized=at.d_h_normalized, success=trial.success, note=trial.note,
    )  # fmt: skip


def rate(outcomes: list[bool]) -> SuccessRate:
    count, successes = len(outcomes), sum(outcomes)
    return SuccessRate(count, successes, successes / count if count else None)


def success_rates(lines: list[TrialLine]) -> SuccessRates:
    """Per AT (those with trials, in order of their first trial) and per quality level."""
    per_at: dict[int, list[TrialLine]] = {}
    per_level: dict[str, list[bool]] = {level: [] for level in QUALITY_LEVELS}
    for line in lines:
        per_at.setdefault(line.at_id, []).append(line)
        per_level.setdefault(line.quality, []).append(line.success)
    return SuccessRates(
        per_at=tuple(
            ATSuccessRate(
                at_id=at_id,
                at_key=group[0].at_key,
                component_id=group[0].component_id,
                quality=group[0].quality,
                d_h=group[0].d_h,
                result=rate([line.success for line in group]),
            )  # fmt: skip
            for at_id, group in per_at.items()
        ),
        per_quality={level: rate(outcomes) for level, outcomes in per_level.items()},
    )


def trials_csv(lines: list[TrialLine]) -> str:
    """CSV with the header `CSV_COLUMNS`; times in ISO 8601 UTC, success as 1/0."""
    out = io.StringIO()
    writer = csv.writer(out)
    writer.writerow(CSV_COLUMNS)
    for line in lines:
        writer.writerow([
            line.trial_id, line.created_at.isoformat() if line.created_at else "", line.at_id,
            line.at_key, line.component_id, line.component, line.quality, line.d_h,
            line.d_h_normalized, int(line.success), line.note,
        ])  # fmt: skip
    return out.getvalue()
