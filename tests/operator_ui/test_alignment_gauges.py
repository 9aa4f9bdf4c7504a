"""The alignment gauges' HTML: stage marked, bars green only within tolerance, resent only
when what they show changes."""

from __future__ import annotations

import re

import viser

from operator_ui.alignment import alignment
from operator_ui.alignment_gauges import (
    FAR_RGB,
    NEAR_RGB,
    NO_TARGET_HTML,
    OK_RGB,
    AlignmentGauges,
    gauges_html,
)
from sim.transforms import se3
from tests.operator_ui.test_alignment import COMMANDED, PRESHAPE, STANDOFF, TARGET


def _html(live, pulses) -> str:
    return gauges_html(alignment(live, pulses, TARGET, STANDOFF, PRESHAPE, COMMANDED))


def test_grasped_is_all_green_and_marked() -> None:
    text = _html(TARGET, COMMANDED)
    assert 'data-stage="grasped"' in text
    assert re.search(r'data-current="true"[^>]*>grasped<', text)
    assert len(re.findall('data-current="true"', text)) == 1
    assert FAR_RGB not in text and NEAR_RGB not in text and OK_RGB in text


def test_far_errors_are_red_and_the_goal_is_named() -> None:
    text = _html(TARGET @ se3(None, (0.2, 0.0, -0.3)), PRESHAPE)
    assert 'data-stage="approach"' in text and "pre-grasp pose" in text
    assert FAR_RGB in text


def test_none_is_the_hint_and_unchanged_content_is_not_resent() -> None:
    assert gauges_html(None) == NO_TARGET_HTML
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        gauges = AlignmentGauges(server)
        readout = alignment(TARGET, COMMANDED, TARGET, STANDOFF, PRESHAPE, COMMANDED)
        assert gauges.show(readout) and not gauges.show(readout)
        assert gauges.sent == 1 and gauges.handle.content == gauges.content
        assert gauges.show(None) and gauges.content == NO_TARGET_HTML
    finally:
        server.stop()
