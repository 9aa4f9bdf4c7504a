"""Bodies of /api/trials: a recorded trial, a page of trials and the success rates."""

from __future__ import annotations

from server.web.schemas.base import Body


class TrialBody(Body):
    id: int
    at_id: int
    success: bool
    note: str
    created_at: str


class TrialLineBody(Body):
    """A trial with its AT and component."""

    id: int
    created_at: str | None
    at_id: int
    at_key: str
    component_id: int
    component: str
    quality: str
    d_h: float
    success: bool
    note: str


class TrialPage(Body):
    trials: list[TrialLineBody]
    next_before: int | None
    """The next page's `before` (None: this is the last page)."""


class RateBody(Body):
    count: int
    successes: int
    rate: float | None


class ATRateBody(Body):
    at_id: int
    at_key: str
    component_id: int
    quality: str
    d_h: float
    count: int
    successes: int
    rate: float | None


class RatesBody(Body):
    """The success rate per quality level and per AT (the paper's Table I)."""

    per_quality: dict[str, RateBody]
    per_at: list[ATRateBody]


__all__ = ["ATRateBody", "RateBody", "RatesBody", "TrialBody", "TrialLineBody", "TrialPage"]
