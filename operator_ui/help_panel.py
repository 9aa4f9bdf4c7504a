"""The console's Help folder, collapsed: what the colours, the strip and the controls mean, so
that the panels keep to the state they show."""

from __future__ import annotations

import viser

from operator_ui.ghost_legend import LEGEND

ENABLE_HINT = (
    "**E-STOP** and **Hold to enable motion** are pinned at the top left of the view: motion "
    "is enabled only while you hold the button (released on pointer-up, leaving the tab or "
    "closing it). To teleoperate: lock a target, *Take control*, *Start teleoperation*, then "
    "hold the enable; the control you need next is the green one."
)
STRIP_HINT = (
    "**Status strip** (under the E-STOP): who holds control, the latch, the teleoperation "
    "state and why it holds, the locked target and the loop's median latency (glove → hand, "
    "camera → arm)."
)
KEYS_HINT = "**Views**: keys O (operator), T (top), S (side), F (hand follow)."
HELP = (ENABLE_HINT, STRIP_HINT, LEGEND, KEYS_HINT)
HELP_ORDER = 1e9
"""After every other folder, shared or a console's own (viser numbers elements from 1 up)."""


def add_help(server: viser.ViserServer) -> viser.GuiFolderHandle:
    """The Help folder every console shares, at the end of the panel, collapsed."""
    gui = server.gui
    with gui.add_folder("Help", order=HELP_ORDER, expand_by_default=False) as folder:
        for text in HELP:
            gui.add_markdown(text)
    return folder
