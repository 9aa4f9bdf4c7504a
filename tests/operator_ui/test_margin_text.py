"""The console shows an AT's extraction margin in newtons and its perturbed runs, where measured."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from operator_ui.ghost_style import ghost_color, ghost_label
from server.console.text import lock_details
from sim import at_file
from sim.at_selection import d_h_color

SHIPPED = Path(__file__).resolve().parents[1] / "data" / "default_cell_ats.json"


def test_the_margin_and_the_pass_rate_are_shown_where_measured() -> None:
    at = next(t for s in at_file.load(SHIPPED) for t in s.templates if t.validation.extracted)
    assert "margin" not in ghost_label(1, at)  # a version 2 AT has no margin
    assert "extraction margin" not in lock_details(at)
    measured = replace(
        at,
        validation=replace(
            at.validation, extraction_margin_n=4.25, robustness_pass_rate=0.75, robustness_runs=16
        ),
    )
    assert "margin 4.2 N" in ghost_label(1, measured) or "margin 4.3 N" in ghost_label(1, measured)
    details = lock_details(measured)
    assert "extraction margin: **4.2 N**" in details or "extraction margin: **4.3 N**" in details
    assert "75 % of 16" in details
    # The robustness colour is the pass rate's.
    assert measured.robustness == 0.75
    assert ghost_color([measured], 0, "robustness") == d_h_color(0.25)
