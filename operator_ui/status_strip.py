"""The console's status strip, always in view under the pinned safety bar: who holds control,
the latch, the teleoperation state and why it holds, the locked target and the loop's latency,
in one line ("Control: console-3 (you) · Latch: released · Teleop: running — holding: enable
released · Target: A #1 · Loop: hand 1.2 ms / arm 24 ms").

Each console's strip is an empty element of its own GUI carrying the line in
`data-atconsole-strip` (and `data-atconsole-strip-alert` while the latch is engaged); the page's
script (pages/status_strip.js) shows it over the view.
"""

from __future__ import annotations

import html
from collections.abc import Mapping
from typing import Any

import viser

from operator_ui.teleop_badge import StatusBadge, raw_state

NO_VALUE = "—"
HOLD_WORDS = {"deadman": "enable released", "clutch": "clutch released"}
"""A hold reason in the operator's words (others: the reason, underscores as spaces)."""


def control_field(control: Mapping[str, Any] | None) -> str:
    if control is None:
        return NO_VALUE
    holder = control.get("holder")
    if holder is None:
        return "nobody"
    return f"{holder['name']} (you)" if control.get("you_hold_control") else str(holder["name"])


def latch_field(latch: Mapping[str, Any] | None) -> str:
    latch = latch or {}
    if latch.get("estop"):
        text = "E-STOP"
    else:
        text = f"fault: {latch['fault']}" if latch.get("fault") else "released"
    return f"{text} (NOT stored)" if latch.get("persist_error") else text


def teleop_state(status: Mapping[str, Any]) -> tuple[str, bool]:
    """A running loop's state in the strip's words, and whether it shows at once (as the
    panel's badge: a `StatusBadge` describer)."""
    immediate = raw_state(status)[1]
    if status.get("estop_latched") or status.get("fault"):
        return "running — holding: latched", immediate
    if status.get("moving"):
        return "running — following", immediate
    reason = str(status.get("hold_reason") or "unknown")
    return f"running — holding: {HOLD_WORDS.get(reason, reason.replace('_', ' '))}", immediate


def latency_field(status: Mapping[str, Any]) -> str:
    """The loop's p50 glove -> hand and camera -> arm latency, or NO_VALUE when it is stopped."""
    if not status.get("running"):
        return NO_VALUE
    latency = status.get("latency_ms") or {}

    def p50(stage: str) -> str:
        if stage not in latency:
            return NO_VALUE
        ms = float(latency[stage]["p50_ms"])
        return f"{ms:.1f} ms" if ms < 10 else f"{ms:.0f} ms"

    return f"hand {p50('glove_to_hand')} / arm {p50('camera_to_arm')}"


def format_strip(status: Mapping[str, Any], teleop: str) -> str:
    """The strip's line for a console's status (the service's, with its `control` and the
    locked `target`'s name); `teleop` the teleoperation field."""
    fields = {
        "Control": control_field(status.get("control")),
        "Latch": latch_field(status.get("latch")),
        "Teleop": teleop,
        "Target": status.get("target") or "none",
        "Loop": latency_field(status),
    }
    return " · ".join(f"{name}: {value}" for name, value in fields.items())


def strip_html(text: str, alert: bool) -> str:
    flag = ' data-atconsole-strip-alert="true"' if alert else ""
    return f'<span data-atconsole-strip="{html.escape(text)}"{flag}></span>'


class StatusStrip:
    """A console's strip in `gui`; `show(status, now)` (now: monotonic s) updates it when its
    line changes, the teleoperation state through its own badge (hysteresis)."""

    def __init__(self, gui: viser.GuiApi) -> None:
        self._badge = StatusBadge(teleop_state)
        self.text = format_strip({}, "stopped")
        self.alert = False
        self.handle = gui.add_html(strip_html(self.text, self.alert))

    def show(self, status: Mapping[str, Any], now: float) -> None:
        teleop = self._badge.show(status, now) if status.get("running") else "stopped"
        text = format_strip(status, teleop)
        alert = bool((status.get("latch") or {}).get("engaged"))
        if (text, alert) != (self.text, self.alert):
            self.text, self.alert = text, alert
            self.handle.content = strip_html(text, alert)
