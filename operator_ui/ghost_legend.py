"""The Ghosts panel's legend: what a ghost's colour means, the colour scale, the set's
validation verdict and how many of its ATs the arm reaches."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from sim.affordance_template import ATSet
from sim.at_selection import d_h_color

COLOR_MODE_LABELS = {
    "rank in the set": "rank",
    "d_h (paper)": "d_h",
    "robustness (simulated)": "robustness",
}
"""The Ghosts panel's colour modes (dropdown label: GhostFilter.color_by), the default first."""
_METRICS = {
    "rank": "rank in the set (red #1 → blue last)",
    "d_h": "normalised d_h, the hand's centre to the object's COM (red small → blue large)",
    "robustness": "robustness, the simulated hold and extraction (red 1 → blue 0)",
}


LEGEND = (
    "**Ghost colours**: by rank in the set by default (red #1 → blue last); *Colour by* "
    "switches to normalised d_h (the hand's centre to the part's COM, eq. 2) or to the "
    "simulated robustness; dark grey: out of the arm's reach. Top N follows the ranking (grasps "
    "that extracted the part in simulation first). Click a ghost (or step with Next / Previous) "
    "to lock it; then only it is drawn, with its approach path and pre-grasp pose."
)
"""The Help folder's explanation of the ghosts (operator_ui/help_panel.py)."""


def legend(color_by: str) -> str:
    """The panel's one-line legend in colour mode `color_by`: the metric the colour shows."""
    return f"**Colour: {_METRICS[color_by]}**; dark grey: out of the arm's reach."


def format_reach(total: int, checked: int | None, unreachable: int) -> str:
    """The reachable count of a set of `total` ATs in the cell: `checked` of them known so far
    (None: not checked, e.g. a preview), `unreachable` of those out of reach."""
    if total == 0 or checked is None:
        return ""
    reachable = checked - unreachable
    if checked < total:
        return f"**Reachable:** checking ({reachable} of {checked} checked ATs so far)"
    others = " (the others drawn dark grey)" if unreachable else ""
    return f"**Reachable:** {reachable} of {total} ATs{others}"


def format_validation(at_set: ATSet | None, note: str = "") -> str:
    """The set's simulated validation in one block: how many ATs extract, its verdict, and
    `note` (markdown, e.g. that the set is stale) on a line of its own."""
    if at_set is None:
        return "No AT set for this component yet."
    count = len(at_set.templates)
    extracting = sum(t.validation.extracted for t in at_set.templates)
    text = (
        f"**Validation:** {extracting} of {count} ATs extract the part in simulation.  \n"
        f"{at_set.stats.validation.verdict}"
    )
    return f"{text}\n\n{note}" if note else text


def legend_image(width: int = 256, height: int = 14) -> NDArray[np.uint8]:
    """RGB image (height, width, 3) uint8 of the d_h colour scale, best (0) on the left."""
    row = np.array([d_h_color(t) for t in np.linspace(0.0, 1.0, width)]) * 255.0
    return np.rint(np.broadcast_to(row, (height, width, 3))).astype(np.uint8)
