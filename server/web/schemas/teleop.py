"""Bodies of /api/teleop: the loop's state and latency, and the switches' answers.

The status's keys past `alignment` are there only in some states (`control` with a control
lease, the loop's once teleoperation was started, `tracker_rejections` and `wrist_outcomes`
with a camera channel): the route answers them unset-excluded, as the service returns them."""

from __future__ import annotations

from typing import Any

from server.web.schemas.base import Body, OkBody
from server.web.schemas.control import ControlBody, LatchBody


class StageLatency(Body):
    """Milliseconds over the retained samples of one stage."""

    count: int
    p50_ms: float
    p99_ms: float
    max_ms: float


class TeleopStatusBody(Body):
    running: bool
    last_error: str | None
    estop_latched: bool
    fault: str | None
    latch: LatchBody
    motion_enabled: bool
    alignment: dict[str, Any] | None
    """The live alignment onto the locked AT (operator_ui.alignment), None without a lock."""
    control: ControlBody | None = None
    finger_lut: str | None = None
    # the loop's (server/teleop/records.py TeleopStatus), once started
    channels: list[str] | None = None
    moving: bool | None = None
    hold_reason: str | None = None
    deadman: bool | None = None
    clutch_engaged: bool | None = None
    arm_reason: str | None = None
    cycles: int | None = None
    arm_commands: int | None = None
    hand_commands: int | None = None
    rejected_glove_frames: int | None = None
    stale_at_write: int | None = None
    safety_counts: dict[str, int] | None = None
    latency_ms: dict[str, StageLatency] | None = None
    tracker_rejections: dict[str, int] | None = None
    wrist_outcomes: dict[str, int] | None = None


class EstopBody(OkBody):
    stored: bool
    persist_error: str | None


class DeadmanBody(OkBody):
    motion_enabled: bool
    """The console's own state after the request (running, not latched, held)."""


__all__ = ["DeadmanBody", "EstopBody", "StageLatency", "TeleopStatusBody"]
