"""The Help folder: collapsed, last in the panel, with the prose the panels no longer carry."""

from __future__ import annotations

import viser

from operator_ui.ghost_legend import LEGEND
from operator_ui.help_panel import ENABLE_HINT, add_help


def test_help_is_collapsed_last_and_holds_the_legend_and_the_enable_hint() -> None:
    server = viser.ViserServer(port=0, verbose=False)
    try:
        other = server.gui.add_folder("Teleoperation")
        folder = add_help(server)
        assert not folder.expand_by_default and folder.order > other.order
        texts = [child.content for child in folder._children.values()]
        assert LEGEND in texts and ENABLE_HINT in texts
    finally:
        server.stop()
