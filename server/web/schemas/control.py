"""Bodies of /api/control: who holds control, and the motion latch."""

from __future__ import annotations

from server.web.schemas.base import Body


class HolderBody(Body):
    """The holder of control, for display (never its credential)."""

    name: str
    since: float
    lease_s: float
    expires_in_s: float


class ControlBody(Body):
    holder: HolderBody | None
    max_lease_s: float
    you_hold_control: bool


class ControlTaken(ControlBody):
    credential: str
    """The new holder's credential, answered once: present it in X-Atconsole-Control."""


class LatchBody(Body):
    """The motion latch (server/safety/latch.py) with whether its newest state is stored."""

    estop: bool
    estop_by: str | None
    fault: str | None
    faults: list[str]
    estop_count: int
    fault_count: int
    changed_at: float
    engaged: bool
    stored: bool
    persist_error: str | None


__all__ = ["ControlBody", "ControlTaken", "HolderBody", "LatchBody"]
