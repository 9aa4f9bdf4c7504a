"""The teleoperation panel's status text for each state of the loop."""

from __future__ import annotations

from operator_ui.teleop_panel import format_status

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


def test_latches_take_precedence_over_motion() -> None:
    assert "E-STOP latched" in format_status(RUNNING | {"estop_latched": True})
    assert "hand link lost" in format_status(RUNNING | {"fault": "hand link lost"})
    held = format_status(RUNNING | {"moving": False, "hold_reason": "stale_input"})
    assert "Holding** (stale_input)" in held
