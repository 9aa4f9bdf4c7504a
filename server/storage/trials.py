"""Extraction-trial reports: success rates per AT and per quality level (Table I), CSV export."""

from __future__ import annotations

import csv
import io
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import Integer, Select, cast, func, select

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


def trial_lines_query(
    component_id: int | None = None,
    at_id: int | None = None,
    *,
    newest_first: bool = False,
    limit: int | None = None,
    before: int | None = None,
) -> Select:
    """Trials with the columns of their AT and set they are reported with (not the ATs' JSON),
    oldest first or a page newest first (at most `limit`, ids below `before`); rows feed
    `trial_line`."""
    trial = ExtractionTrialRow
    query = (
        select(
            trial.id, trial.created_at, trial.at_id, ATRow.at_key, ATSetRow.component_id,
            ATSetRow.component_name, ATRow.quality, ATRow.d_h, ATRow.d_h_normalized,
            trial.success, trial.note,
        )
        .join(ATRow, trial.at_id == ATRow.id)
        .join(ATSetRow, ATRow.at_set_id == ATSetRow.id)
        .order_by(trial.id.desc() if newest_first else trial.id)
        .limit(limit)
    )  # fmt: skip
    if component_id is not None:
        query = query.where(ATSetRow.component_id == component_id)
    if at_id is not None:
        query = query.where(trial.at_id == at_id)
    if before is not None:
        query = query.where(trial.id < before)
    return query


def trial_line(*columns: object) -> TrialLine:
    """One row of `trial_lines_query`."""
    (trial_id, created_at, at_id, at_key, component_id, component, quality, d_h, normalized,
     success, note) = columns  # fmt: skip
    return TrialLine(
        trial_id=int(trial_id), created_at=aware(created_at), at_id=int(at_id),
        at_key=str(at_key), component_id=int(component_id), component=str(component),
        quality=str(quality), d_h=float(d_h), d_h_normalized=float(normalized),
        success=bool(success), note=str(note),
    )  # type: ignore[arg-type]  # fmt: skip


def rates_query(component_id: int | None = None) -> Select:
    """Trials counted in the database per AT (attempts, successes), in order of each AT's first
    trial: rows feed `success_rates`."""
    trial = ExtractionTrialRow
    query = (
        select(
            ATRow.id, ATRow.at_key, ATSetRow.component_id, ATRow.quality, ATRow.d_h,
            func.count(trial.id), func.sum(cast(trial.success, Integer)),
        )
        .join(ATRow, trial.at_id == ATRow.id)
        .join(ATSetRow, ATRow.at_set_id == ATSetRow.id)
        .group_by(ATRow.id, ATRow.at_key, ATSetRow.component_id, ATRow.quality, ATRow.d_h)
        .order_by(func.min(trial.id))
    )  # fmt: skip
    if component_id is not None:
        query = query.where(ATSetRow.component_id == component_id)
    return query


def rate(count: int, successes: int) -> SuccessRate:
    return SuccessRate(count, successes, successes / count if count else None)


def success_rates(rows: list[tuple]) -> SuccessRates:
    """Per AT (those with trials, in order of their first trial) and per quality level, from
    the rows of `rates_query`."""
    per_at = []
    per_level: dict[str, list[int]] = {level: [0, 0] for level in QUALITY_LEVELS}
    for at_id, at_key, component_id, quality, d_h, count, successes in rows:
        count, successes = int(count), int(successes or 0)
        per_at.append(
            ATSuccessRate(
                at_id=int(at_id),
                at_key=at_key,
                component_id=int(component_id),
                quality=quality,
                d_h=float(d_h),
                result=rate(count, successes),
            )  # fmt: skip
        )
        level = per_level.setdefault(quality, [0, 0])
        level[0] += count
        level[1] += successes
    return SuccessRates(
        per_at=tuple(per_at),
        per_quality={level: rate(*counts) for level, counts in per_level.items()},
    )


def trials_csv(lines: Iterable[TrialLine]) -> str:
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
