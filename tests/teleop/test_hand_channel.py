"""The glove -> lookup -> safety -> hand path of the loop, over UDP with the simulated hand."""

from __future__ import annotations

import gc
import threading
import time

import numpy as np
import pytest

from drivers.errors import DriverError
from drivers.glove.axis_studio_sender import BvhReplaySender
from server.safety.latch import LatchError
from server.safety.limits import SafetyLimits
from server.teleop.loop import TeleopConfig, TeleopLoop
from tests.teleop.waiting import wait_cycles, wait_until


@pytest.fixture
def hand_loop(glove_stream, sim_hand, lookup):
    loop = TeleopLoop(arm=None, hand=sim_hand, glove=glove_stream.receiver, lookup=lookup)
    loop.start()
    yield loop
    loop.stop()


def test_glove_stream_drives_the_hand_with_fresh_commands(hand_loop, glove_stream, sim_hand):
    hand_loop.controls.press_deadman()
    glove_stream.start(max_frames=700)  # open -> fist at 240 Hz
    assert wait_until(lambda: max(sim_hand.read_state().pulses[:5]) > 1000, timeout=6.0)
    glove_stream.join()
    assert hand_loop.status().hand_commands > 20
    commands = list(hand_loop.commands)
    assert all(c.hand is not None and c.arm is None for c in commands)
    ages = [c.decided_at - c.glove_stamp for c in commands]
    assert max(ages) <= hand_loop.config.limits.max_input_age
    assert min(ages) >= 0.0
    latencies = hand_loop.latency.summary()
    assert {"glove_pickup", "lookup", "safety", "hand_write", "glove_to_hand"} <= set(latencies)
    assert latencies["glove_to_hand"].count == len(hand_loop.latency.samples("glove_to_hand")) > 20


def test_silent_glove_holds_the_hand_within_the_watchdog_age(hand_loop, glove_stream, sim_hand):
    hand_loop.controls.press_deadman()
    sent = 400
    glove_stream.start(max_frames=sent)
    glove_stream.join()
    receiver = glove_stream.receiver
    wait_until(lambda: receiver.latest_frame().frame_index == sent - 1, timeout=1.0)
    last_packet = receiver.latest_frame().stamp
    assert wait_until(lambda: hand_loop.status().hold_reason == "stale_input", timeout=2.0)
    hold = next(h for h in reversed(hand_loop.holds) if h.reason == "stale_input")
    # The safety property, whatever the load: nothing decided or sent from an input older than
    # 100 ms. The hold itself comes within the watchdog age plus one cycle on an idle machine
    # (benchmarks/soak_teleop.py measures it); here only a dead watchdog would exceed 0.5 s.
    assert hold.input_stamp == pytest.approx(last_packet) and hold.at - last_packet < 0.5
    for c in hand_loop.commands:
        assert c.decided_at - c.glove_stamp <= 0.1 and c.sent_at - c.input_stamp <= 0.1
    written = hand_loop.status().hand_commands
    wait_cycles(hand_loop, 30)
    status = hand_loop.status()
    assert status.hand_commands == written and not status.moving
    assert status.safety_counts.get("stale_input", 0) > 0


def test_resumed_glove_after_a_stall_sends_only_new_postures(hand_loop, glove_stream):
    hand_loop.controls.press_deadman()
    fast = BvhReplaySender(glove_stream.sender.bvh, *glove_stream.sender.target, speed=8.0)
    fast.run(max_frames=700)  # up to the fist
    assert wait_until(lambda: hand_loop.status().hold_reason == "stale_input", timeout=2.0)
    stalled_at = time.monotonic()
    glove_stream.sender.loop = True  # the open hand again, until the loop has written some
    glove_stream.start()
    assert wait_until(lambda: [c for c in hand_loop.commands if c.written_at > stalled_at],
                      timeout=10.0), "no command after the glove resumed"  # fmt: skip
    new = [c for c in hand_loop.commands if c.written_at > stalled_at]
    assert all(c.glove_stamp > stalled_at for c in new)  # none from a frame before the stall


def test_deadman_released_sends_nothing(hand_loop, glove_stream):
    glove_stream.start(max_frames=240)
    glove_stream.join()
    status = hand_loop.status()
    assert status.hand_commands == 0 and status.hold_reason in ("deadman", "stale_input")
    assert status.safety_counts.get("deadman", 0) > 0


def test_estop_latches_until_released_and_rearmed(hand_loop, glove_stream, sim_hand):
    glove_stream.sender.loop = True
    hand_loop.controls.press_deadman()
    glove_stream.start()
    assert wait_until(lambda: hand_loop.status().hand_commands > 5)
    hand_loop.latch.press_estop("test")
    assert sim_hand.halted  # at once, from this thread: not at the next cycle
    assert wait_until(lambda: hand_loop.status().hold_reason == "estop", timeout=2.0)
    sent = hand_loop.status().hand_commands
    hand_loop.controls.press_deadman()  # the deadman alone does not restart motion
    wait_cycles(hand_loop, 20)
    assert hand_loop.status().hand_commands == sent and hand_loop.status().estop_latched
    with pytest.raises(LatchError, match="release the enable switch"):
        hand_loop.latch.rearm(deadman_held=hand_loop.controls.deadman_held())
    assert hand_loop.status().estop_latched and sim_hand.halted
    hand_loop.controls.release_deadman()
    hand_loop.latch.rearm(deadman_held=hand_loop.controls.deadman_held())
    assert not hand_loop.status().estop_latched and not sim_hand.halted
    hand_loop.controls.press_deadman()
    assert wait_until(lambda: hand_loop.status().moving, timeout=2.0)


def test_hand_driver_failure_latches_a_fault(hand_loop, glove_stream, sim_hand, monkeypatch):
    glove_stream.sender.loop = True
    hand_loop.controls.press_deadman()
    glove_stream.start()
    assert wait_until(lambda: hand_loop.status().hand_commands > 5)

    def unplugged(_cmd) -> None:
        raise DriverError("hand link lost")

    monkeypatch.setattr(sim_hand, "send_pulses", unplugged)
    assert wait_until(lambda: hand_loop.status().fault is not None, timeout=2.0)
    status = hand_loop.status()
    assert "hand link lost" in status.fault
    assert wait_until(lambda: hand_loop.status().hold_reason == "fault", timeout=2.0)
    monkeypatch.undo()
    wait_cycles(hand_loop, 10)
    assert hand_loop.status().fault is not None  # latched: a working driver does not clear it
    hand_loop.controls.release_deadman()
    hand_loop.latch.clear_fault(deadman_held=False)
    assert hand_loop.status().fault is None


def test_a_loop_needs_a_complete_channel(glove_stream, lookup):
    with pytest.raises(ValueError, match="needs a glove and a hand"):
        TeleopLoop(arm=None, hand=None, glove=glove_stream.receiver, lookup=lookup,
                   config=TeleopConfig())  # fmt: skip


def test_what_exists_before_the_loop_starts_is_out_of_the_collectors_reach(
    glove_stream, sim_hand, lookup
):
    """A full collection holds the interpreter lock while it scans (150-220 ms in a started
    console): the loop freezes the heap as it starts, so collections during teleoperation
    scan only what was allocated since, and a held-over object is not among them."""
    before = [object()]  # a container: tracked by the collector until it is frozen
    assert any(o is before for o in gc.get_objects())
    loop = TeleopLoop(arm=None, hand=sim_hand, glove=glove_stream.receiver, lookup=lookup)
    loop.start()
    try:
        assert not any(o is before for o in gc.get_objects())
        assert gc.get_freeze_count() > len(gc.get_objects())
    finally:
        loop.stop()


def test_only_a_cycle_that_resumes_motion_reads_the_hand(glove_stream, sim_hand, lookup):
    """Reading the hand is a bus transaction under the cycle's lock: cycles that hold (the
    deadman released) and the watchdog's never read it; the glove cycle that resumes does."""
    reads: list[str] = []
    read_state = sim_hand.read_state

    def counted_read():
        reads.append(threading.current_thread().name)
        return read_state()

    sim_hand.read_state = counted_read
    loop = TeleopLoop(arm=None, hand=sim_hand, glove=glove_stream.receiver, lookup=lookup)
    loop.start()
    try:
        glove_stream.start()  # streams until the fixture stops it
        assert wait_until(lambda: loop.status().hand_commands == 0 and loop.status().cycles > 0)
        wait_cycles(loop, 60)  # glove and watchdog cycles, all holding: deadman released
        assert reads == [] and loop.status().hold_reason == "deadman"
        loop.controls.press_deadman()
        assert wait_until(lambda: loop.status().moving, timeout=5.0)
        assert reads and set(reads) == {"teleop-glove"}
    finally:
        loop.stop()


def test_an_unexpected_driver_error_latches_a_fault_and_the_loop_keeps_cycling(
    hand_loop, glove_stream, sim_hand
):
    """A driver bug (an exception that is no DriverError) must not end a loop thread: the
    cycle's error latches a fault, the hand is held, and the watchdog keeps cycling."""

    def broken():  # as a driver decoding a reply that does not answer its read
        raise ValueError("need 2 registers, got 0")

    sim_hand.read_state = broken  # read by the glove cycle that resumes motion
    hand_loop.controls.press_deadman()
    glove_stream.start()
    assert wait_until(lambda: hand_loop.status().fault is not None, timeout=5.0)
    assert "cycle failed: ValueError: need 2 registers, got 0" in hand_loop.status().fault
    glove_stream.stop.set()
    wait_cycles(hand_loop, 20)  # only the watchdog cycles now: it is alive
    assert hand_loop.status().hold_reason == "fault" and not hand_loop.status().moving


def test_a_hand_only_loop_checks_the_fingers_where_the_arm_is(glove_stream, sim_hand, sim_arm,
                                                               lookup):  # fmt: skip
    """No camera, so the arm is not driven, but the collision guard gets its measured joints
    with each new hand command, and its refusal holds the hand (a guard refusing any index
    flexion past 1000 pulses stands in for a housing wall)."""
    seen: list[tuple[tuple[float, ...], tuple[int, ...]]] = []

    def guard(arm_q, hand_pulses):
        seen.append((tuple(arm_q), tuple(hand_pulses)))
        return "hand link index_distal 1.0 mm into the housing" if hand_pulses[1] > 1000 else None

    config = TeleopConfig(limits=SafetyLimits(arm_guard=guard))
    loop = TeleopLoop(arm=sim_arm, hand=sim_hand, glove=glove_stream.receiver, lookup=lookup,
                      config=config)  # fmt: skip
    loop.start()
    try:
        loop.controls.press_deadman()
        glove_stream.start(max_frames=700)  # open -> fist
        assert wait_until(lambda: loop.status().safety_counts.get("workspace", 0) > 0, timeout=6.0)
        glove_stream.join()
        assert max(c.hand[1] for c in loop.commands if c.hand is not None) <= 1000
        assert sim_hand.read_state().pulses[1] <= 1000
        arm_at = tuple(sim_arm.read_state().positions)
        assert seen and all(np.allclose(q, arm_at) for q, _ in seen)
        assert loop.status().arm_commands == 0  # the arm was read, never driven
    finally:
        loop.stop()
