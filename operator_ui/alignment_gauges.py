"""The alignment gauges of the Target panel: the stage, the palm's error per approach-frame axis
and in orientation, and each finger's closure, as bars coloured green within tolerance.

`gauges_html(alignment)` is pure (an `Alignment` or None in, HTML out); `AlignmentGauges` holds
the panel's HTML element and resends it only when what it shows changed, so it can be fed at
the robot-state rate.
"""

from __future__ import annotations

import html
import math
import threading

import viser

from operator_ui.alignment import STAGES, Alignment, PoseError
from operator_ui.guidance import ORIENTATION_TOLERANCE_RAD, POSITION_TOLERANCE_M

POSITION_SPAN_MM = 50.0
"""A position bar's half width (mm): errors beyond it fill the bar."""
ORIENTATION_SPAN_DEG = 45.0
OK_RGB = "#2f9e44"
NEAR_RGB = "#f08c00"  # within three tolerances
FAR_RGB = "#c92a2a"
AXIS_NAMES = ("x (lateral)", "y (lateral)", "z (approach)")
NO_TARGET_HTML = (
    '<div class="atconsole-gauges" data-stage="none" style="font-size:12px;opacity:0.8">'
    "Alignment: lock a ghost to see the gauges.</div>"
)


def _colour(error: float, tolerance: float) -> str:
    if error < tolerance:
        return OK_RGB
    return NEAR_RGB if error < 3.0 * tolerance else FAR_RGB


def _row(label: str, value: str, bar: str) -> str:
    return (
        '<div style="display:flex;align-items:center;gap:6px;margin:1px 0">'
        f'<span style="width:78px;flex:none">{html.escape(label)}</span>'
        '<span style="flex:1;height:10px;background:#e9ecef;position:relative;'
        f'border-radius:2px">{bar}</span>'
        f'<span style="width:64px;flex:none;text-align:right;font-variant-numeric:tabular-nums">'
        f"{html.escape(value)}</span></div>"
    )


def _centred_bar(value: float, span: float, colour: str) -> str:
    """A bar from the centre towards the sign of `value`, full at |value| >= span."""
    width = 50.0 * min(abs(value) / span, 1.0)
    left = 50.0 if value >= 0 else 50.0 - width
    return (
        '<span style="position:absolute;left:50%;top:0;bottom:0;width:1px;background:#868e96">'
        f'</span><span style="position:absolute;left:{left:.1f}%;width:{width:.1f}%;top:1px;'
        f'bottom:1px;background:{colour}"></span>'
    )


def _fill_bar(fraction: float, colour: str, marker: float | None = None) -> str:
    width = 100.0 * min(max(fraction, 0.0), 1.0)
    out = (
        f'<span style="position:absolute;left:0;width:{width:.1f}%;top:1px;bottom:1px;'
        f'background:{colour}"></span>'
    )
    if marker is not None:
        out += (
            f'<span style="position:absolute;left:{100.0 * marker:.1f}%;top:-2px;bottom:-2px;'
            'width:2px;background:#212529"></span>'
        )
    return out


def _pose_rows(error: PoseError) -> list[str]:
    tol_mm = 1000.0 * POSITION_TOLERANCE_M
    rows = [
        _row(name, f"{v:+.0f} mm", _centred_bar(v, POSITION_SPAN_MM, _colour(abs(v), tol_mm)))
        for name, v in zip(AXIS_NAMES, error.position_mm, strict=True)
    ]
    tol_deg = math.degrees(ORIENTATION_TOLERANCE_RAD)
    rows.append(
        _row(
            "orientation",
            f"{error.orientation_deg:.1f}°",
            _fill_bar(
                error.orientation_deg / ORIENTATION_SPAN_DEG,
                _colour(error.orientation_deg, tol_deg),
                marker=tol_deg / ORIENTATION_SPAN_DEG,
            ),
        )
    )
    return rows


def _stage_chips(stage: str) -> str:
    chips = []
    for name in STAGES:
        current = name == stage
        style = (
            f"background:{OK_RGB if name == 'grasped' else '#1c7ed6'};color:white;font-weight:700"
            if current
            else "background:#e9ecef;color:#495057"
        )
        chips.append(
            f'<span data-current="{str(current).lower()}" style="padding:1px 5px;'
            f'border-radius:3px;{style}">{name}</span>'
        )
    return '<div style="display:flex;gap:3px;margin-bottom:4px">' + "→".join(chips) + "</div>"


def gauges_html(readout: Alignment | None) -> str:
    """The gauges for an alignment (None: the hint to lock a target)."""
    if readout is None:
        return NO_TARGET_HTML
    error = readout.current
    parts = [
        f'<div class="atconsole-gauges" data-stage="{readout.stage}" style="font-size:12px">',
        _stage_chips(readout.stage),
        f"<div><b>Palm to the {readout.goal} pose</b> — "
        f"{error.distance_mm:.0f} mm, {error.orientation_deg:.0f}° "
        f"(tol {1000 * POSITION_TOLERANCE_M:.0f} mm, "
        f"{math.degrees(ORIENTATION_TOLERANCE_RAD):.0f}°)</div>",
        *_pose_rows(error),
        "<div style='margin-top:4px'><b>Fingers</b> — closure to the AT's posture (| = AT)</div>",
    ]
    for finger in readout.fingers:
        parts.append(
            _row(
                finger.name,
                f"{finger.error:+d} p",
                _fill_bar(
                    finger.closure / 1.25,
                    OK_RGB if finger.ok else NEAR_RGB,
                    marker=1.0 / 1.25,
                ),
            )
        )
    parts.append("</div>")
    return "".join(parts)


class AlignmentGauges:
    """The gauges' HTML element in the current GUI container of `server`."""

    def __init__(self, server: viser.ViserServer) -> None:
        self._lock = threading.Lock()
        self._content = NO_TARGET_HTML
        self.handle = server.gui.add_html(self._content)
        self.sent = 0
        """How many times the gauges were resent (each a change of what they show)."""

    def show(self, readout: Alignment | None) -> bool:
        """Show `readout`; True if the element was resent (False: nothing visible changed)."""
        content = gauges_html(readout)
        with self._lock:
            if content == self._content:
                return False
            self._content = content
            self.sent += 1
        self.handle.content = content
        return True

    @property
    def content(self) -> str:
        return self._content
