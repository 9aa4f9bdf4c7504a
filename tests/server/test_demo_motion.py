"""The idle demo moves the simulated arm and hand through their drivers, and stops cleanly."""

from __future__ import annotations

import time

import pytest

import server.console.demo_motion as demo_motion
from drivers import build_driver
from operator_ui import default_cell_path, load_cell
from server.console.demo_motion import DemoMotion

HOME = load_cell(default_cell_path()).home_arm_positions


def test_demo_sways_the_sim_arm_and_closes_the_hand(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(demo_motion, "HALF_CYCLE_S", 0.4)
    arm = build_driver("arm", {"type": "sim", "initial_positions": list(HOME)})
    hand = build_driver("hand", {"type": "sim"})
    with arm, hand:
        demo = DemoMotion(arm, hand, HOME)
        demo.start()
        time.sleep(0.35)
        moved = arm.read_state().positions
        closing = hand.read_state().pulses
        demo.stop()
        assert abs(moved[0] - HOME[0]) > 0.05  # S swings towards home + SWAY
        assert closing[1] > 100  # the index curls
        time.sleep(2.0)  # the move in flight ends; a running demo would have swung back by now
        settled = arm.read_state().positions
        time.sleep(0.9)
        assert arm.read_state().positions == pytest.approx(settled, abs=1e-9)


def test_the_demo_ends_when_the_drivers_are_halted(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(demo_motion, "HALF_CYCLE_S", 0.05)
    arm = build_driver("arm", {"type": "sim", "initial_positions": list(HOME)})
    hand = build_driver("hand", {"type": "sim"})
    with arm, hand:
        demo = DemoMotion(arm, hand, HOME)
        demo.start()
        deadline = time.monotonic() + 5.0
        while arm.read_state().positions == HOME and time.monotonic() < deadline:
            time.sleep(0.01)
        arm.halt()  # what an e-stop or a fault does to the drivers
        hand.halt()
        held = arm.wait_for_state(time.monotonic(), 0.5).positions
        while demo.running and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not demo.running  # its next move was refused: it ended by itself
        assert arm.wait_for_state(time.monotonic() + 0.05, 0.5).positions == held
        demo.stop()
