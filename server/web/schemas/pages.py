"""Body of /api/health."""

from __future__ import annotations

from server.web.schemas.base import Body


class HealthBody(Body):
    status: str
    robot_updates: int
    selected: str | None
    """The consoles' default component (new browsers open on it), not any one browser's."""


__all__ = ["HealthBody"]
