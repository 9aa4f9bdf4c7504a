"""The status strip's line: control, latch, teleoperation state and hold reason, target, loop
latency; each field terse, "—" where there is nothing to say."""

from __future__ import annotations

import viser

from operator_ui.status_strip import StatusStrip, format_strip, teleop_state
from operator_ui.teleop_badge import TRANSIENT_HOLD_S
from tests.operator_ui.test_teleop_panel import RUNNING

YOU = {"holder": {"name": "console-3"}, "you_hold_control": True}
OTHER = {"holder": {"name": "console-4"}, "you_hold_control": False}
LATENCY = {
    "glove_to_hand": {"p50_ms": 1.23, "p99_ms": 2.0},
    "camera_to_arm": {"p50_ms": 24.4, "p99_ms": 40.0},
}


def test_a_stopped_console_with_nobody_in_control() -> None:
    status = {"running": False, "control": {"holder": None}, "latch": {"engaged": False}}
    assert format_strip(status, "stopped") == (
        "Control: nobody · Latch: released · Teleop: stopped · Target: none · Loop: —"
    )


def test_a_running_console_in_control_with_a_target() -> None:
    status = RUNNING | {"control": YOU, "target": "A #1", "latency_ms": LATENCY}
    status |= {"moving": False, "hold_reason": "deadman"}
    teleop, immediate = teleop_state(status)
    assert immediate
    assert format_strip(status, teleop) == (
        "Control: console-3 (you) · Latch: released · Teleop: running — holding: enable "
        "released · Target: A #1 · Loop: hand 1.2 ms / arm 24 ms"
    )


def test_latch_and_other_holder_and_missing_stages() -> None:
    latch = {"engaged": True, "estop": True, "persist_error": "disk full"}
    status = RUNNING | {"control": OTHER, "latch": latch, "estop_latched": True}
    line = format_strip(status, teleop_state(status)[0])
    assert "Control: console-4 ·" in line and "Latch: E-STOP (NOT stored)" in line
    assert "Teleop: running — holding: latched" in line
    assert "Loop: hand 0.8 ms / arm —" in line  # RUNNING has no camera stage
    fault = format_strip({"latch": {"fault": "hand link lost"}}, "stopped")
    assert "Latch: fault: hand link lost" in fault
    stale = teleop_state(RUNNING | {"moving": False, "hold_reason": "stale_input"})
    assert stale == ("running — holding: stale input", False)


def test_the_strip_updates_its_element_only_when_its_line_changes() -> None:
    server = viser.ViserServer(port=0, verbose=False)
    try:
        strip = StatusStrip(server.gui)
        assert 'data-atconsole-strip="Control: — · Latch: released' in strip.handle.content
        status = RUNNING | {"control": YOU, "target": "B #2"}
        strip.show(status, 0.0)
        assert "Teleop: running — following" in strip.text and "Target: B #2" in strip.text
        held = status | {"moving": False, "hold_reason": "stale_input"}
        strip.show(held, 0.1)  # a transient hold shows only once it lasts
        assert "following" in strip.text
        strip.show(held, 0.1 + TRANSIENT_HOLD_S)
        assert "holding: stale input" in strip.text
        strip.show(status | {"latch": {"engaged": True, "estop": True}}, 1.0)
        assert strip.alert and "data-atconsole-strip-alert" in strip.handle.content
    finally:
        server.stop()
