"""Bodies of /api/demos: recorded episodes."""

from __future__ import annotations

from typing import Any

from server.web.schemas.base import Body


class EpisodeBody(Body):
    id: int
    operator: str
    at_id: int | None
    at_key: str | None
    component: str | None
    trial_id: int | None
    outcome: str | None
    note: str
    samples: int
    frames: int
    duration_s: float
    counts: dict[str, Any]
    """The recorder's per-stream counters (written, dropped, late)."""
    complete: bool
    recording: bool
    started_at: str
    ended_at: str | None


class EpisodePage(Body):
    episodes: list[EpisodeBody]
    next_before: int | None
    """The next page's `before` (None: this is the last page)."""


__all__ = ["EpisodeBody", "EpisodePage"]
