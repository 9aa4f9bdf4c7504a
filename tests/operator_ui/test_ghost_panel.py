"""The Ghosts panel: colour by rank by default (d_h one click away, the legend naming the
metric), Top N kept as the operator chose it across sets, the reachable count and the dark grey
of the ghosts out of reach."""

from __future__ import annotations

import colorsys
import dataclasses
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from operator_ui.ghost_controls import DEFAULT_TOP_N
from operator_ui.ghost_legend import format_reach
from operator_ui.ghost_style import UNREACHABLE_RGB, GhostFilter
from sim import at_file
from sim.affordance_template import ATSet

SHIPPED = Path(__file__).resolve().parents[1] / "data" / "default_cell_ats.json"


@pytest.fixture(scope="module")
def a_set() -> ATSet:
    """A's shipped set: its #1 has the largest d_h of the three (blue by d_h)."""
    (a,) = [s for s in at_file.load(SHIPPED) if s.component == "A"]
    assert len(a.templates) == 3 and a.templates[0].d_h_normalized == 1.0
    return a


def _sized(at_set: ATSet, count: int) -> ATSet:
    """A set of `count` ATs: copies of `at_set`'s, renamed, in rank order."""
    templates = [
        dataclasses.replace(at_set.templates[k % len(at_set.templates)], id=f"A-{k:03d}")
        for k in range(count)
    ]
    return dataclasses.replace(at_set, templates=tuple(templates))


def _show(console: SimpleNamespace, at_set: ATSet) -> None:
    console.panel.show_ats("A", console.scene.vis_T_object("A"), at_set)


def _palm_colours(console: SimpleNamespace) -> np.ndarray:
    return console.panel.ghosts.handles["palm"].batched_colors


def _hue(rgb: np.ndarray) -> float:
    return colorsys.rgb_to_hsv(*(np.asarray(rgb) / 255.0))[0]


def test_colour_follows_the_rank_by_default_and_d_h_is_one_click_away(console, a_set) -> None:
    controls = console.panel.controls
    assert GhostFilter().color_by == "rank"
    _show(console, a_set)
    controls.top_n_slider.value = len(a_set.templates)
    assert "Colour: rank in the set (red #1 → blue last)" in controls.legend_markdown.content
    colours = _palm_colours(console)
    assert console.panel.ghosts.shown_ids == tuple(t.id for t in a_set.templates)
    np.testing.assert_array_equal(colours[0], [255, 0, 0])  # #1 the reddest
    np.testing.assert_array_equal(colours[-1], [0, 0, 255])  # the last blue
    hues = [_hue(c) for c in colours]
    assert hues == sorted(hues) and len(set(hues)) == len(hues)  # monotone toward blue
    controls.color_mode_dropdown.value = "d_h (paper)"  # one click
    np.testing.assert_array_equal(
        _palm_colours(console), np.rint([np.array(t.color) * 255 for t in a_set.templates])
    )
    np.testing.assert_array_equal(_palm_colours(console)[0], [0, 0, 255])  # #1: large d_h
    assert "Colour: normalised d_h" in controls.legend_markdown.content
    controls.color_mode_dropdown.value = "rank in the set"
    _show(console, _sized(a_set, 1))  # a single AT is red
    np.testing.assert_array_equal(_palm_colours(console), [[255, 0, 0]])


def test_top_n_stays_the_operators_choice_across_sets(console, a_set) -> None:
    panel, controls = console.panel, console.panel.controls
    one, eleven = _sized(a_set, 1), _sized(a_set, 11)
    controls.chosen_top_n = DEFAULT_TOP_N  # a fresh console's
    _show(console, eleven)
    assert (controls.top_n_slider.value, controls.top_n_slider.max) == (DEFAULT_TOP_N, 11)
    assert len(panel.ghosts.shown_ids) == DEFAULT_TOP_N
    _show(console, one)  # the slider at its maximum of 1 ...
    assert (controls.top_n_slider.value, controls.top_n_slider.max) == (1, 1)
    _show(console, eleven)  # ... is not a choice of "all"
    assert controls.top_n_slider.value == DEFAULT_TOP_N
    assert len(panel.ghosts.shown_ids) == DEFAULT_TOP_N
    controls.top_n_slider.value = 5  # the operator's choice
    _show(console, one)
    _show(console, a_set)
    assert controls.top_n_slider.value == 3 and controls.top_n_slider.max == 3
    _show(console, eleven)
    assert controls.top_n_slider.value == 5 and len(panel.ghosts.shown_ids) == 5
    controls.top_n_slider.value = DEFAULT_TOP_N


def test_reachable_count_and_dark_grey_ghosts(console, a_set) -> None:
    panel, controls = console.panel, console.panel.controls
    _show(console, a_set)
    controls.top_n_slider.value = len(a_set.templates)
    assert controls.reach_markdown.content == ""  # not known yet
    out = a_set.templates[0].id
    panel.set_reachability(frozenset({out}), 1)
    assert controls.reach_markdown.content == "**Reachable:** checking (0 of 1 checked ATs so far)"
    panel.set_reachability(frozenset({out}), 3)
    assert controls.reach_markdown.content == (
        "**Reachable:** 2 of 3 ATs (the others drawn dark grey)"
    )
    assert UNREACHABLE_RGB == (55, 55, 55)
    for mode in ("rank in the set", "d_h (paper)", "robustness (simulated)"):
        controls.color_mode_dropdown.value = mode
        np.testing.assert_array_equal(_palm_colours(console)[0], UNREACHABLE_RGB)  # exact
    controls.color_mode_dropdown.value = "rank in the set"
    controls.others_checkbox.value = True
    panel.set_locked(a_set.templates[1].id)  # the others greyed: the unreachable stays dark
    np.testing.assert_array_equal(_palm_colours(console)[0], UNREACHABLE_RGB)
    panel.set_locked(None)
    controls.others_checkbox.value = False
    panel.set_reachability(frozenset(), 3)
    assert controls.reach_markdown.content == "**Reachable:** 3 of 3 ATs"
    assert format_reach(3, None, 0) == "" and format_reach(0, 0, 0) == ""
