"""The console's latch outlives teleoperation loops and server processes (a hypothesis state
machine over the real service, the replay glove and the simulated hand), and faults raised by
many threads at once all latch."""

from __future__ import annotations

import threading
from collections import Counter
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    RuleBasedStateMachine,
    invariant,
    precondition,
    rule,
    run_state_machine_as_test,
)

from drivers.hand.sim_hand import SimHand, SimHandConfig
from server.core.settings import Settings
from server.safety.latch import MotionLatch
from server.teleop.errors import TeleopError
from server.teleop.loop import TeleopLoop
from server.teleop.service import TeleopService
from tests.teleop.waiting import wait_cycles, wait_until


class LatchAcrossRestarts(RuleBasedStateMachine):
    """Model: the latch (e-stop, fault) and the deadman; the system: a TeleopService on a data
    dir, restarted as a new process would (a new service and latch read from the same file)."""

    hand: SimHand
    data_dir: Path
    seen: Counter[str] = Counter()  # what the runs exercised (asserted at the end)

    def __init__(self) -> None:
        super().__init__()
        self.hand.resume()
        self.estop = self.fault = self.deadman = self.running = False
        self.service = self._new_service()

    def _new_service(self) -> TeleopService:
        settings = Settings(data_dir=self.data_dir, glove_driver="replay")
        return TeleopService(settings, arm=None, hand=self.hand,
                             latch=MotionLatch.in_data_dir(self.data_dir))  # fmt: skip

    @property
    def latched(self) -> bool:
        return self.estop or self.fault

    @rule(enable=st.booleans())
    def start(self, enable: bool) -> None:
        if self.running:
            self.service.start()  # already running: nothing happens
            return
        if self.latched:
            with pytest.raises(TeleopError, match="not started: .*latched"):
                self.service.start()
            return
        self.service.start()
        self.running, self.deadman = True, False
        self.seen["started"] += 1
        if enable:
            self.press_deadman()

    @precondition(lambda self: self.running)
    @rule()
    def stop(self) -> None:
        self.service.stop()
        self.running = self.deadman = False

    def press_deadman(self) -> None:
        if self.latched:  # a press while latched is refused with the reason
            with pytest.raises(TeleopError, match="enabling motion refused: .*latched"):
                self.service.set_deadman(True)
            assert not self.service.controls.deadman_held()
            return
        assert self.service.set_deadman(True)  # motion enabled, as the console sees it
        self.deadman = True
        self.seen["deadman_pressed"] += 1

    def release_deadman(self) -> None:
        self.service.set_deadman(False)
        self.deadman = False

    @precondition(lambda self: self.running)
    @rule(held=st.booleans())
    def deadman_switch(self, held: bool) -> None:
        self.press_deadman() if held else self.release_deadman()

    @rule(by=st.sampled_from(["console-1", "api"]))
    def press_estop(self, by: str) -> None:
        self.service.press_estop(by)
        self.estop, self.deadman = True, False

    @rule()
    def driver_fault(self) -> None:
        loop = self.service.loop
        if self.running and loop is not None:
            loop.report_fault("hand link lost (injected)")
        else:
            self.service.latch.report_fault("hand link lost (injected)")
        self.fault, self.deadman = True, False

    @rule()
    def rearm(self) -> None:
        if self.estop and self.deadman:
            with pytest.raises(TeleopError, match="release the enable switch"):
                self.service.rearm()
            return
        self.service.rearm()
        self.estop = False

    @rule()
    def clear_fault(self) -> None:
        if self.fault and self.estop:  # recovering powers the hand: not while e-stopped
            with pytest.raises(TeleopError, match="e-stop is latched"):
                self.service.clear_fault()
            return
        if self.fault and self.deadman:
            with pytest.raises(TeleopError, match="release the enable switch"):
                self.service.clear_fault()
            return
        self.service.clear_fault()
        self.fault = False

    @rule()
    def recover(self) -> None:
        """What an operator does after an e-stop or a fault: release, re-arm, clear."""
        self.release_deadman()
        self.rearm()
        self.clear_fault()

    @rule()
    def restart_process(self) -> None:
        self.seen["restart_latched" if self.latched else "restart_released"] += 1
        self.service.stop()
        self.hand.resume()  # a new process starts with fresh drivers...
        self.service = self._new_service()  # ...and the latch from the file halts them again
        self.running = self.deadman = False

    @invariant()
    def latch_matches_the_model(self) -> None:
        self.seen["steps"] += 1
        state = self.service.latch.state
        assert state.estop == self.estop and (state.fault is not None) == self.fault
        assert self.hand.halted == self.latched

    @invariant()
    def nothing_moves_while_latched(self) -> None:
        loop = self.service.loop
        if not (self.latched and self.running and loop is not None):
            return
        self.seen["latched_while_running"] += 1
        written = self.hand.commands_accepted
        wait_cycles(loop, 5)
        assert self.hand.commands_accepted == written

    @invariant()
    def enabled_and_released_moves(self) -> None:
        loop = self.service.loop
        if self.latched or not (self.running and self.deadman) or loop is None:
            return
        self.seen["enabled"] += 1
        assert wait_until(lambda: loop.status().moving, timeout=5.0), loop.status()

    def teardown(self) -> None:
        self.service.stop()


@pytest.fixture(scope="module")
def shared_hand():
    hand = SimHand(SimHandConfig(full_stroke_s=0.5))
    hand.connect()
    yield hand
    hand.disconnect()


def test_the_latch_outlives_loops_and_processes(shared_hand, tmp_path_factory) -> None:
    machine = LatchAcrossRestarts
    machine.hand = shared_hand
    counter = iter(range(10_000))

    class Machine(machine):
        def __init__(self) -> None:
            type(self).data_dir = tmp_path_factory.mktemp(f"latch{next(counter)}")
            super().__init__()

    run_state_machine_as_test(
        Machine,
        settings=settings(
            max_examples=60,
            stateful_step_count=20,
            deadline=None,
            derandomize=True,
            suppress_health_check=[HealthCheck.too_slow],
        ),
    )
    seen = LatchAcrossRestarts.seen
    wanted = ("latched_while_running", "enabled", "restart_latched", "restart_released")
    assert all(seen[k] > 0 for k in wanted), seen


def test_faults_raised_by_many_threads_all_latch(glove_stream, sim_hand, lookup) -> None:
    loop = TeleopLoop(arm=None, hand=sim_hand, glove=glove_stream.receiver, lookup=lookup)
    glove_stream.sender.loop = True
    loop.controls.press_deadman()
    glove_stream.start()
    loop.start()
    try:
        assert wait_until(lambda: loop.status().hand_commands > 3)
        threads, per_thread = 12, 20
        barrier = threading.Barrier(threads)

        def raise_faults(i: int) -> None:
            barrier.wait()
            for k in range(per_thread):
                loop.report_fault(f"injected fault {i}.{k}")

        workers = [threading.Thread(target=raise_faults, args=(i,)) for i in range(threads)]
        for w in workers:
            w.start()
        for w in workers:
            w.join()
        state = loop.latch.state
        assert state.fault_count == threads * per_thread and state.fault is not None
        assert sim_hand.halted
        assert wait_until(lambda: loop.status().hold_reason == "fault", timeout=2.0)
        written = loop.status().hand_commands
        wait_cycles(loop, 20)
        assert loop.status().hand_commands == written
    finally:
        loop.stop()
