"""The teleoperation badge: stable under transient holds, immediate for safety and the
operator's own holds."""

from __future__ import annotations

from operator_ui.teleop_badge import FOLLOWING, TRANSIENT_HOLD_S, StatusBadge

MOVING = {"running": True, "moving": True}
STALE = {"running": True, "moving": False, "hold_reason": "stale_input"}
DEADMAN = {"running": True, "moving": False, "hold_reason": "deadman"}


def test_a_flickering_transient_hold_does_not_show() -> None:
    badge = StatusBadge()
    now = 0.0
    assert badge.show(MOVING, now) == FOLLOWING
    for _ in range(40):  # stale input on and off every 0.1 s for 4 s
        now += 0.1
        assert badge.show(STALE, now) == FOLLOWING
        now += 0.1
        assert badge.show(MOVING, now) == FOLLOWING


def test_a_lasting_transient_hold_shows_after_the_hysteresis() -> None:
    badge = StatusBadge()
    badge.show(MOVING, 0.0)
    assert badge.show(STALE, 1.0) == FOLLOWING
    assert badge.show(STALE, 1.0 + TRANSIENT_HOLD_S / 2) == FOLLOWING
    assert badge.show(STALE, 1.0 + TRANSIENT_HOLD_S) == "**Holding** (stale_input)."
    assert badge.show(MOVING, 1.0 + TRANSIENT_HOLD_S + 0.01) == FOLLOWING  # back at once


def test_safety_and_operator_holds_show_at_once() -> None:
    badge = StatusBadge()
    badge.show(MOVING, 0.0)
    assert badge.show(DEADMAN, 0.01) == "**Holding** (deadman)."
    assert "E-STOP latched" in badge.show(DEADMAN | {"estop_latched": True}, 0.02)
    assert "motor overheated" in badge.show(MOVING | {"fault": "motor overheated"}, 0.03)
    assert StatusBadge().show(STALE, 5.0) == "**Holding** (stale_input)."  # first status
