"""E-stop stops delivery and stale points are dropped at the device: the loop streaming to the
MotoROS emulator over TCP while the controller answers BUSY."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from drivers.arm.motoros_arm import MotorosArm
from drivers.arm.motoros_config import MotorosConfig
from drivers.arm.motoros_emulator import MotorosEmulator
from tests.teleop.conftest import HOME_ARM
from tests.teleop.test_arm_channel import blank_video  # noqa: F401 (fixture)
from tests.teleop.test_arm_motion import SteadyWrist, make_loop, replay_camera  # noqa: F401
from tests.teleop.waiting import wait_cycles, wait_until


@pytest.fixture
def motoros_rig(replay_camera) -> Iterator[tuple]:  # noqa: F811
    with MotorosEmulator(motion_port=0, state_port=0, initial_positions=HOME_ARM) as emu:
        arm = MotorosArm(MotorosConfig(host="127.0.0.1", motion_port=emu.motion_port,
                                       state_port=emu.state_port))  # fmt: skip
        with arm:
            tracker = SteadyWrist()
            loop, wrist = make_loop(arm, replay_camera, tracker)
            loop.start()
            try:
                loop.controls.press_deadman()
                wrist.engage_clutch()
                tracker.go()
                assert wait_until(lambda: loop.status().arm_commands > 5, timeout=10.0)
                yield loop, arm, emu
            finally:
                loop.stop()


def test_estop_during_a_busy_wait_sends_nothing_more(motoros_rig) -> None:
    loop, arm, emu = motoros_rig
    emu.busy_replies = 10**9  # the writer blocks in BUSY retries; newer points wait for it
    assert wait_until(lambda: emu.status().busy_replies_sent > 3, timeout=5.0)
    loop.latch.press_estop("test")
    assert arm.halted and not emu.status().in_motion
    sent = arm.stats.point_frames_sent
    assert emu.status().points_received == sent
    wait_cycles(loop, 30)  # camera cycles go on deciding; nothing reaches the controller
    assert arm.stats.point_frames_sent == sent == emu.status().points_received
    assert loop.status().hold_reason == "estop" and loop.status().fault is None
    emu.busy_replies = 0
    loop.controls.release_deadman()
    loop.latch.rearm(deadman_held=False)
    loop.controls.press_deadman()
    assert wait_until(lambda: emu.status().points_received > sent + 2, timeout=5.0)


def test_points_older_than_the_watchdog_age_are_dropped_not_sent_late(motoros_rig) -> None:
    loop, arm, emu = motoros_rig
    emu.busy_replies = 60  # ~300 ms of BUSY at the driver's 5 ms retry period
    assert wait_until(lambda: emu.busy_replies == 0, timeout=5.0)
    assert wait_until(lambda: loop.arm_writer.stats.sent > 5, timeout=5.0)
    assert arm.stats.points_expired + loop.arm_writer.stats.expired > 0
    written = [c for c in loop.commands if c.arm is not None]
    assert written and all(c.sent_at - c.input_stamp <= 0.1 for c in written)
    assert loop.status().fault is None and loop.status().stale_at_write > 0
