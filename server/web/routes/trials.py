"""Extraction trials: outcomes recorded against the locked AT, success rates, CSV export."""

from __future__ import annotations

from fastapi import APIRouter
from fastapi.responses import PlainTextResponse
from pydantic import BaseModel, Field

from server.web.deps import StoreDep, TrialsDep
from server.web.routes.params import BeforeQuery, IdField, IdQuery, LimitQuery, next_before
from server.web.schemas.trials import (
    ATRateBody,
    RateBody,
    RatesBody,
    TrialBody,
    TrialLineBody,
    TrialPage,
)

router = APIRouter(prefix="/api/trials", tags=["trials"])


class TrialRequest(BaseModel):
    success: bool
    note: str = Field("", max_length=2000)
    at_id: IdField | None = None  # default: the locked AT


@router.post("", status_code=201)
def add_trial(request: TrialRequest, trials: TrialsDep) -> TrialBody:
    # NotFoundError (no such AT): 404; NoTargetError (none given, none locked): 409
    trial = trials.record(request.success, request.note, request.at_id)
    return TrialBody(
        id=trial.id,
        at_id=trial.at_id,
        success=trial.success,
        note=trial.note,
        created_at=trial.created_at.isoformat(),
    )


@router.get("")
def list_trials(
    store: StoreDep,
    limit: LimitQuery = 100,
    before: BeforeQuery = None,
    at_id: IdQuery = None,
    component_id: IdQuery = None,
) -> TrialPage:
    """Trials with their AT, newest first, a page at a time (`next_before`: the next page's
    `before`), of every AT, one AT or one component."""
    lines = store.trial_page(limit, before, at_id=at_id, component_id=component_id)
    return TrialPage(
        trials=[
            TrialLineBody(
                id=t.trial_id,
                created_at=t.created_at.isoformat() if t.created_at else None,
                at_id=t.at_id,
                at_key=t.at_key,
                component_id=t.component_id,
                component=t.component,
                quality=t.quality,
                d_h=t.d_h,
                success=t.success,
                note=t.note,
            )
            for t in lines
        ],
        next_before=next_before([t.trial_id for t in lines], limit),
    )


@router.get("/rates")
def success_rates(store: StoreDep, component_id: IdQuery = None) -> RatesBody:
    """Success rate per AT and per quality level (the paper's Table I)."""
    rates = store.success_rates(component_id)
    return RatesBody(
        per_quality={
            level: RateBody(count=r.count, successes=r.successes, rate=r.rate)
            for level, r in rates.per_quality.items()
        },
        per_at=[
            ATRateBody(
                at_id=a.at_id,
                at_key=a.at_key,
                component_id=a.component_id,
                quality=a.quality,
                d_h=a.d_h,
                count=a.result.count,
                successes=a.result.successes,
                rate=a.result.rate,
            )
            for a in rates.per_at
        ],
    )


class CsvResponse(PlainTextResponse):
    media_type = "text/csv"


@router.get(
    ".csv",
    response_class=CsvResponse,
    responses={200: {"description": "the trials as CSV (extraction_trials.csv)"}},
)
def trials_csv(store: StoreDep, component_id: IdQuery = None) -> CsvResponse:
    return CsvResponse(
        store.export_trials_csv(component_id),
        headers={"Content-Disposition": 'attachment; filename="extraction_trials.csv"'},
    )
