"""What the arm executes is what the safety layer limited: points timed from the limiter's
clock play back-to-back within the velocity and acceleration limits, on the simulated arm and
on the MotoROS emulator over TCP; the continuity guard approaches a far first target slowly."""

from __future__ import annotations

import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import pytest

from drivers.arm.motoros_arm import MotorosArm
from drivers.arm.motoros_config import MotorosConfig
from drivers.arm.motoros_emulator import MotorosEmulator
from drivers.camera.replay_camera import ReplayCamera, ReplayCameraConfig
from mapping.arm_ik import ArmIK
from mapping.arm_kinematics import base_T_palm
from mapping.workspace import WorkspaceMap
from server.safety.limits import EventKind
from server.teleop.loop import TeleopLoop
from server.teleop.wrist_channel import WristChannel
from server.teleop.wrist_source import InProcessWristSource
from sim.transforms import se3
from tests.teleop.conftest import HOME_ARM
from tests.teleop.motion_checks import executed_motion, segment_velocity
from tests.teleop.test_arm_channel import Observation, blank_video  # noqa: F401 (fixture)
from tests.teleop.waiting import wait_until

cv2 = pytest.importorskip("cv2")

SPEED = 0.1  # m/s of the scripted wrist
TRAVEL_S = 1.5  # s it moves


class SteadyWrist:
    """The wrist 0.6 m in front of the camera moving along camera +x at SPEED for TRAVEL_S s
    from the first frame after `go()`, then still."""

    def __init__(self) -> None:
        self.t0: float | None = None
        self.going = False
        self.rejections: Counter[str] = Counter()

    def go(self) -> None:
        self.going = True

    def process(self, frame) -> Observation:
        if self.going and self.t0 is None:
            self.t0 = frame.stamp
        t = 0.0 if self.t0 is None else min(frame.stamp - self.t0, TRAVEL_S)
        return Observation(frame.stamp, se3(None, [SPEED * t, 0.0, 0.6]), {})


@dataclass
class ArmRig:
    loop: TeleopLoop
    wrist: WristChannel
    tracker: SteadyWrist
    segments: object = field(default=None)


@pytest.fixture
def replay_camera(blank_video) -> Iterator[ReplayCamera]:  # noqa: F811
    with ReplayCamera(ReplayCameraConfig(path=str(blank_video), loop=True)) as camera:
        yield camera


def make_loop(arm, camera, tracker, ik=None) -> tuple[TeleopLoop, WristChannel]:
    wrist = WristChannel(WorkspaceMap(), ik or ArmIK(), base_T_palm)
    source = InProcessWristSource(camera, tracker)
    loop = TeleopLoop(arm=arm, hand=None, glove=None, lookup=None, wrist_source=source,
                      wrist=wrist)  # fmt: skip
    return loop, wrist


def follow_steady_motion(loop: TeleopLoop, wrist: WristChannel, tracker: SteadyWrist) -> float:
    """Engage, start the wrist, wait for the end of its travel; returns when it started."""
    loop.start()
    loop.controls.press_deadman()
    wrist.engage_clutch()
    assert wait_until(lambda: loop.status().arm_commands > 3, timeout=10.0)
    tracker.go()
    assert wait_until(lambda: tracker.t0 is not None, timeout=5.0)
    assert wait_until(lambda: time.monotonic() > tracker.t0 + TRAVEL_S, timeout=10.0)
    return tracker.t0


def check_steady(loop: TeleopLoop, segments, started: float) -> None:
    limits = loop.config.limits
    motion = executed_motion(segments, limits, after=started + 0.2)
    writer = loop.arm_writer.stats
    assert motion.moving_segments >= 20, motion
    assert motion.velocity_ratio <= 1.0 + 1e-3, motion
    assert motion.acceleration_ratio <= 1.0 + 1e-3, motion
    # The arm does not stop between points, but on a loaded machine a decision can come later
    # than the 50 ms lead allows: the writer then drops the point, the arm stops at the last
    # one and the limiter restarts from rest (a stop, like a hold, then a start from rest
    # within the limits above). A gap followed by motion at once would be a point that reached
    # the arm after it stopped; the writer prevents that by giving each point the arm's idle
    # time as a deadline, but the emulator in this process can itself be scheduled late under
    # load: allowed once.
    assert motion.stops <= writer.starved <= 0.2 * motion.segments, (motion, writer)
    assert motion.late_starts <= 1, (motion, writer)
    assert loop.status().fault is None


def test_sim_arm_executes_the_limited_motion_back_to_back(sim_arm, replay_camera):
    tracker = SteadyWrist()
    loop, wrist = make_loop(sim_arm, replay_camera, tracker)
    try:
        started = follow_steady_motion(loop, wrist, tracker)
    finally:
        loop.stop()
    check_steady(loop, sim_arm.executed_segments(), started)


def test_motoros_arm_executes_the_limited_motion_back_to_back(replay_camera):
    with MotorosEmulator(motion_port=0, state_port=0, initial_positions=HOME_ARM) as emu:
        arm = MotorosArm(MotorosConfig(host="127.0.0.1", motion_port=emu.motion_port,
                                       state_port=emu.state_port))  # fmt: skip
        with arm:
            tracker = SteadyWrist()
            loop, wrist = make_loop(arm, replay_camera, tracker)
            try:
                started = follow_steady_motion(loop, wrist, tracker)
            finally:
                loop.stop()
            check_steady(loop, emu.executed_segments(), started)


class FarIK:
    """An IK that always answers a reachable solution 0.4 rad from home on joint S."""

    reachable, reason = True, ""

    def __init__(self) -> None:
        self.q = (HOME_ARM[0] + 0.4, *HOME_ARM[1:])

    def solve(self, target, seed):
        return self


def test_a_far_first_target_is_approached_slowly_after_start_and_rearm(sim_arm, replay_camera):
    tracker = SteadyWrist()
    ik = FarIK()
    loop, wrist = make_loop(sim_arm, replay_camera, tracker, ik)
    limits = loop.config.limits
    loop.start()
    try:
        loop.controls.press_deadman()
        wrist.engage_clutch()
        assert wait_until(lambda: sim_arm.read_state().positions[0] > HOME_ARM[0] + 0.1, 10.0)
        loop.latch.press_estop("test")  # half way: e-stop, re-arm, enable again
        loop.controls.release_deadman()
        loop.latch.rearm(deadman_held=False)
        loop.controls.press_deadman()
        assert wait_until(
            lambda: sim_arm.read_state().positions[0] > ik.q[0] - limits.continuity_distance,
            timeout=10.0,
        )
    finally:
        loop.stop()
    # Engaged at the start and after the re-arm (and after any further hold, on a busy machine)
    assert loop.status().safety_counts.get(EventKind.CONTINUITY.value, 0) >= 2
    approach = [
        s for s in sim_arm.executed_segments()
        if max(s.start[0], s.end[0]) <= ik.q[0] - limits.continuity_distance
    ]  # fmt: skip
    speeds = [abs(segment_velocity(s)[0]) for s in approach]
    assert len(approach) > 10 and max(speeds) <= limits.approach_velocity * (1 + 1e-6)
    np.testing.assert_allclose(sim_arm.read_state().positions[1:], HOME_ARM[1:], atol=1e-9)
