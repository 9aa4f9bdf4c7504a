"""The teleoperation state as a stable badge: "Following the operator" or "Holding: <reason>",
with hysteresis so a brief transient hold (stale input, a rate clamp) does not make it flicker.

Safety states (stopped, e-stop, fault) and the operator's own holds (deadman, clutch) show at
once; any other hold shows only once it has lasted `TRANSIENT_HOLD_S`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

TRANSIENT_HOLD_S = 0.5
"""A hold for another reason than the operator's or a latch must last this long (s) to show."""
IMMEDIATE_HOLD_REASONS = frozenset({"deadman", "clutch", "estop", "fault"})
FOLLOWING = "**Following the operator.**"


def raw_state(status: Mapping[str, Any]) -> tuple[str, bool]:
    """The state line of a running loop's status and whether it shows at once."""
    if status.get("estop_latched"):
        return "**E-STOP latched**: release the enable switch, then re-arm.", True
    if status.get("fault"):
        return f"**Fault latched**: {status['fault']} (clear it to continue).", True
    if status.get("moving"):
        return FOLLOWING, True
    reason = status.get("hold_reason")
    return f"**Holding** ({reason}).", reason in IMMEDIATE_HOLD_REASONS


Describe = Callable[[Mapping[str, Any]], tuple[str, bool]]
"""A running loop's state as text, and whether it shows at once (`raw_state`'s contract)."""


class StatusBadge:
    """One console's badge; `show(status, now)` gives the line to display (now: monotonic s),
    in the words of `describe`."""

    def __init__(self, describe: Describe = raw_state) -> None:
        self._describe = describe
        self._shown: str | None = None
        self._candidate: str | None = None
        self._since = 0.0

    def show(self, status: Mapping[str, Any], now: float) -> str:
        state, immediate = self._describe(status)
        if state != self._candidate:
            self._candidate, self._since = state, now
        if immediate or self._shown is None or now - self._since >= TRANSIENT_HOLD_S:
            self._shown = state
        return self._shown
