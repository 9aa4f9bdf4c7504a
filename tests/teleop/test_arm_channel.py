"""The camera -> arm path of the loop with the real workspace map, IK and simulated arm; the
wrist tracker is replaced by a scripted one (the MediaPipe path is tested end to end in
test_end_to_end.py), so the wrist motion is known exactly."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
import pytest

from drivers.camera.replay_camera import ReplayCamera, ReplayCameraConfig
from drivers.errors import DriverError
from mapping.arm_ik import ArmIK
from mapping.arm_kinematics import base_T_palm
from mapping.workspace import WorkspaceMap
from server.teleop.loop import TeleopLoop
from server.teleop.wrist_channel import WristChannel
from server.teleop.wrist_source import InProcessWristSource
from sim.transforms import se3
from tests.teleop.waiting import wait_cycles, wait_until

cv2 = pytest.importorskip("cv2")


@dataclass
class Observation:
    stamp: float
    camera_T_wrist: np.ndarray
    timings: dict[str, float] = field(default_factory=dict)


class ScriptedTracker:
    """Sees the wrist 0.6 m in front of the camera, moving along camera +x at `speed` m/s."""

    def __init__(self, speed: float = 0.05) -> None:
        self.speed, self.visible, self.t0 = speed, True, None
        self.rejections: Counter[str] = Counter()

    def process(self, frame) -> Observation | None:
        if not self.visible:
            self.rejections["no_hand"] += 1
            return None
        self.t0 = self.t0 or frame.stamp
        x = self.speed * min(frame.stamp - self.t0, 2.0)
        return Observation(frame.stamp, se3(None, [x, 0.0, 0.6]), {"landmarks": 0.0})


@pytest.fixture(scope="module")
def blank_video(tmp_path_factory):
    path = tmp_path_factory.mktemp("video") / "blank.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30.0, (64, 48))
    for _ in range(30):
        writer.write(np.zeros((48, 64, 3), np.uint8))
    writer.release()
    return path


@pytest.fixture
def arm_loop(sim_arm, blank_video):
    camera = ReplayCamera(ReplayCameraConfig(path=str(blank_video), loop=True))
    tracker = ScriptedTracker()
    wrist = WristChannel(WorkspaceMap(), ArmIK(), base_T_palm)
    with camera:
        source = InProcessWristSource(camera, tracker)
        loop = TeleopLoop(
            arm=sim_arm, hand=None, glove=None, lookup=None, wrist_source=source, wrist=wrist
        )
        loop.start()
        yield loop, tracker, wrist
        loop.stop()


def test_arm_follows_the_wrist_in_the_mapped_direction(arm_loop, sim_arm):
    loop, tracker, wrist = arm_loop
    start = base_T_palm(sim_arm.read_state().positions)[:3, 3]
    loop.controls.press_deadman()
    wrist.engage_clutch()
    tracker.t0 = None  # the wrist's 10 cm start with the frame the clutch engages on, not before

    def moved() -> np.ndarray:
        return base_T_palm(sim_arm.read_state().positions)[:3, 3] - start

    # 10 cm of wrist motion along camera +x (2 s of the scripted wrist, however long it takes)
    assert wait_until(lambda: moved()[1] > 0.095, timeout=20.0), moved()
    # Default calibration: camera +x (the operator's left in the image) is robot base +y.
    assert moved()[1] == pytest.approx(0.1, abs=0.02), moved()
    assert abs(moved()[0]) < 0.02 and abs(moved()[2]) < 0.02, moved()
    assert loop.status().fault is None and loop.latency.summary()["camera_to_arm"].count > 20


def test_lost_wrist_holds_the_arm_within_the_watchdog_age(arm_loop):
    loop, tracker, wrist = arm_loop
    loop.controls.press_deadman()
    wrist.engage_clutch()
    assert wait_until(lambda: loop.status().arm_commands > 10)
    tracker.visible = False
    assert wait_until(lambda: loop.status().hold_reason == "stale_input", timeout=2.0)
    hold = next(h for h in reversed(loop.holds) if h.reason == "stale_input")
    # Held by the watchdog once the last frame is 100 ms old (plus a cycle on an idle machine;
    # benchmarks/soak_teleop.py measures it): only a dead watchdog would take 0.5 s.
    assert 0.1 <= hold.at - hold.input_stamp < 0.5
    # Nothing was decided from, or sent with, an input older than 100 ms, whatever the load.
    arm = [c for c in loop.commands if c.arm is not None]
    assert arm and all(0.0 <= c.decided_at - c.camera_stamp <= 0.1 for c in arm)
    assert all(c.sent_at - c.input_stamp <= 0.1 for c in arm)
    sent = loop.status().arm_commands
    wait_cycles(loop, 30)
    assert loop.status().arm_commands == sent


def test_released_clutch_sends_no_arm_target(arm_loop):
    loop, tracker, wrist = arm_loop
    loop.controls.press_deadman()
    assert wait_until(lambda: wrist.outcomes["clutch_released"] > 5, timeout=10.0)  # never engaged
    status = loop.status()
    assert status.arm_commands == 0 and status.arm_reason == "clutch released"


def test_arm_driver_failure_latches_a_fault(arm_loop, sim_arm, monkeypatch):
    loop, tracker, wrist = arm_loop
    loop.controls.press_deadman()
    wrist.engage_clutch()
    assert wait_until(lambda: loop.status().arm_commands > 5)

    def refused(_target) -> None:
        raise DriverError("arm link lost")

    monkeypatch.setattr(sim_arm, "send_joint_target", refused)
    assert wait_until(lambda: loop.status().fault is not None, timeout=2.0)
    assert "arm link lost" in loop.status().fault
    assert wait_until(lambda: sim_arm.halted, timeout=2.0)  # the fault halts the driver
    assert wait_until(lambda: loop.status().hold_reason == "fault", timeout=2.0)
