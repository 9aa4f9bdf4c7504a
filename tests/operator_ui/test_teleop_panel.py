"""The teleoperation panel's status text for each state of the loop."""

from __future__ import annotations

import viser

from operator_ui.teleop_panel import (
    PRIMARY_COLOR,
    TOP_ORDER,
    TeleopActions,
    TeleopPanel,
    format_status,
    primary_action,
    teleop_possible,
)

RUNNING = {
    "running": True,
    "channels": ["hand", "arm"],
    "moving": True,
    "hold_reason": None,
    "estop_latched": False,
    "fault": None,
    "clutch_engaged": True,
    "arm_commands": 12,
    "hand_commands": 40,
    "arm_reason": "",
    "latency_ms": {"glove_to_hand": {"p50_ms": 0.8, "p99_ms": 1.9, "count": 40, "max_ms": 2.0}},
    "safety_counts": {"pulse_rate": 3},
}


def test_stopped_shows_the_last_error() -> None:
    assert "Stopped" in format_status({"running": False, "last_error": None})
    text = format_status({"running": False, "last_error": "teleoperation not started: no glove"})
    assert "no glove" in text


def test_running_shows_state_channels_latency_and_counts() -> None:
    text = format_status(RUNNING)
    assert "Following the operator" in text
    items = [line for line in text.splitlines() if line.startswith("- ")]
    assert items[:3] == [
        "- channels: hand, arm",
        "- clutch: engaged",
        "- commands: arm 12, hand 40",
    ]
    assert "| glove -> hand | 0.80 | 1.90 |" in text and "pulse_rate 3" in text


def test_the_latency_table_shows_every_camera_stage_in_pipeline_order() -> None:
    from server.teleop.latency import CAMERA_STAGES

    summary = {"p50_ms": 1.0, "p99_ms": 2.0, "count": 9, "max_ms": 3.0}
    text = format_status(RUNNING | {"latency_ms": dict.fromkeys(CAMERA_STAGES, summary)})
    rows = [line.split(" |")[0][2:] for line in text.splitlines() if line.endswith("| 2.00 |")]
    assert rows == [
        "camera -> arm",
        "grab (decode)",
        "pickup",
        "colour conversion",
        "hand landmarks",
        "PnP",
        "filter",
        "workspace map",
        "IK",
        "safety",
        "arm write",
    ]


def test_latches_take_precedence_over_motion() -> None:
    assert "E-STOP latched" in format_status(RUNNING | {"estop_latched": True})
    assert "hand link lost" in format_status(RUNNING | {"fault": "hand link lost"})
    held = format_status(RUNNING | {"moving": False, "hold_reason": "stale_input"})
    assert "Holding** (stale_input)" in held


NOBODY = {"holder": None, "you_hold_control": False}
YOU = {"holder": {"name": "console-1"}, "you_hold_control": True}
OTHER = {"holder": {"name": "console-2"}, "you_hold_control": False}


def test_teleoperation_is_possible_with_a_target_or_running_unless_another_holds_control() -> None:
    assert not teleop_possible({"control": NOBODY, "running": False, "target": None})
    assert teleop_possible({"control": NOBODY, "running": False, "target": "A #1"})
    assert teleop_possible({"control": YOU, "running": True, "target": None})
    assert not teleop_possible({"control": OTHER, "running": True, "target": "A #1"})


def test_the_primary_action_is_the_one_the_console_needs_next() -> None:
    assert primary_action({"control": NOBODY}) == "take"
    assert primary_action({"control": OTHER}) is None
    assert primary_action({"control": YOU, "running": False}) == "start"
    assert primary_action({"control": YOU, "running": True}) is None  # the enable's turn
    assert primary_action({"control": YOU, "estop_latched": True}) == "rearm"
    assert primary_action({"control": YOU, "running": True, "fault": "x"}) == "clear_fault"


def test_the_panel_moves_to_the_top_and_colours_its_primary_button() -> None:
    server = viser.ViserServer(port=0, verbose=False)
    try:
        noop = TeleopActions(*(lambda *_: None for _ in range(5)))
        panel = TeleopPanel(server, noop, lambda _: None, with_control=True)
        with server.gui.add_folder("Component") as shared:  # a folder every console shares
            pass
        assert panel.take_button is not None
        assert panel.take_button.color == PRIMARY_COLOR and panel.start_button.color is None
        home = panel.folder.order
        panel.show({"control": NOBODY, "running": False, "target": "A #1"})
        assert panel.folder.order == TOP_ORDER < shared.order
        panel.show({"control": YOU, "running": False, "target": "A #1"})
        assert panel.start_button.color == PRIMARY_COLOR and panel.take_button.color is None
        panel.show({"control": YOU, "running": True, "estop_latched": True, "target": None})
        assert panel.rearm_button.color == PRIMARY_COLOR and panel.start_button.color is None
        panel.show({"control": OTHER, "running": True, "target": "A #1"})
        assert panel.folder.order == home
        assert all(b.color is None for b in (panel.take_button, panel.start_button))
    finally:
        server.stop()
