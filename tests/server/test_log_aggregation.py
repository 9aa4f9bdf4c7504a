"""Aggregated warnings: one line per reason per period, with the count held back."""

from __future__ import annotations

import logging

from server.core.log_aggregation import AggregatedWarnings


def test_one_line_per_reason_per_second_with_counts(caplog) -> None:
    now = [0.0]
    log = logging.getLogger("test.aggregation")
    warnings = AggregatedWarnings(log, period_s=1.0, clock=lambda: now[0])
    with caplog.at_level(logging.WARNING, logger="test.aggregation"):
        logged = []
        for cycle in range(250):  # 5 s of a 50 Hz loop, one stale input per cycle
            now[0] = cycle * 0.02
            logged.append(warnings.warn("stale_input", f"stale {cycle}"))
            if cycle % 50 == 0:
                logged.append(warnings.warn("pulse_rate", "clamped"))
    lines = [r.getMessage() for r in caplog.records]
    stale = [line for line in lines if line.startswith("stale")]
    assert len(stale) == 5 and stale[0] == "stale 0"  # the first at once, then once a second
    assert stale[1] == "stale 50 (and 49 more stale_input in the last 1.0 s)"
    assert sum(line.startswith("clamped") for line in lines) == 5  # its own window
    assert sum(logged) == len(lines) == 10
