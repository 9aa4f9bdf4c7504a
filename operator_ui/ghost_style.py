"""How ghosts look and which are drawn: their opacity and colours (rank, d_h or robustness,
greyed when another AT is locked, dark grey when the arm cannot reach them), the filter and the
label text."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sim.affordance_template import QUALITY_LEVELS, AffordanceTemplate
from sim.at_selection import d_h_color

GHOST_OPACITY = 1.0
"""Opacity of every ghost: solid, so a few ghosts read as hands. A material opacity, not one
per instance: the browser rebuilds a batch whose per-instance opacities change (and draws it as
transparent, sorted every frame), while new instance poses or colours only update it."""
DIM_GREY_MIX = 0.75
"""Fraction of grey mixed into the colour of the other ghosts while an AT is locked."""
_GREY = np.array([128.0, 128.0, 128.0])
UNREACHABLE_RGB = (55, 55, 55)
"""Dark grey of a ghost the arm cannot reach in the current cell: the grey itself, whatever
the colour mode or the lock, so it never reads as a pale colour."""


@dataclass(frozen=True)
class GhostFilter:
    """Which ATs are drawn: quality levels shown, at most `top_n` (in the set's rank order:
    grasps that hold first), or none; and what their colour shows: `color_by` "rank" (the
    set's order, red #1 to blue last), "d_h" (the paper's normalised d_h, red best) or
    "robustness" (the simulated validation, red = 1). While an AT is locked only it is drawn,
    unless `others_when_locked` (then greyed)."""

    qualities: frozenset[str] = frozenset(QUALITY_LEVELS)
    top_n: int | None = None
    visible: bool = True
    color_by: str = "rank"
    others_when_locked: bool = False


COLOR_MODES = ("rank", "d_h", "robustness")


def ghost_label(rank: int, template: AffordanceTemplate) -> str:
    """The text beside a ghost: its rank (1 = best) and scores (the extraction margin in N
    where the validation measured it)."""
    margin = template.validation.extraction_margin_n
    margin_text = "" if margin is None else f" · margin {margin:.1f} N"
    return (
        f"#{rank} {template.quality} · robustness {template.robustness:.2f}{margin_text} · "
        f"d_h {1000 * template.d_h:.0f} mm"
    )


NOT_HOLDING_TEXT = "does not hold in simulation"
NOT_HOLDING_RGB = (150, 150, 150)
"""Grey of a caging grasp that did not hold, shown on request: never a target."""


def not_holding_label(rank: int, template: AffordanceTemplate) -> str:
    """The text beside a caging grasp that did not hold in simulation."""
    held = template.validation.directions_held
    return f"{NOT_HOLDING_TEXT} · caging #{rank} · held in {held} of 6 directions"


def ghost_color(
    templates: Sequence[AffordanceTemplate], index: int, color_by: str
) -> tuple[float, float, float]:
    """RGB in [0, 1] of the ghost of `templates[index]` (a set, in rank order) in a colour
    mode (COLOR_MODES): by rank, #1 red to the last blue (a single AT red)."""
    if color_by == "rank":
        return d_h_color(index / (len(templates) - 1) if len(templates) > 1 else 0.0)
    if color_by == "robustness":
        return d_h_color(1.0 - templates[index].robustness)
    return templates[index].color


def ghost_colors(
    templates: Sequence[AffordanceTemplate],
    shown: Sequence[int],
    color_by: str,
    locked: str | None,
    unreachable: Collection[str],
) -> NDArray[np.uint8]:
    """RGB (N, 3) 0-255 of the ghosts of `templates[i]` for i in `shown` (`templates`: the set,
    in rank order): their colour mode's colour, greyed when another AT is `locked`,
    UNREACHABLE_RGB when the arm cannot reach them (`unreachable` ids)."""
    drawn = [templates[i] for i in shown]
    rgb = [ghost_color(templates, i, color_by) for i in shown]
    colors = np.array(rgb, dtype=np.float64).reshape(-1, 3) * 255.0
    if locked is not None:
        is_locked = np.array([t.id == locked for t in drawn])
        dimmed = (1.0 - DIM_GREY_MIX) * colors + DIM_GREY_MIX * _GREY
        colors = np.where(is_locked[:, None], colors, dimmed)
    if unreachable:
        out = np.array([t.id in unreachable for t in drawn])
        colors = np.where(out[:, None], np.array(UNREACHABLE_RGB, dtype=np.float64), colors)
    return np.rint(colors).astype(np.uint8)
