"""Real drivers for the teleoperation tests: the Axis Studio receiver fed by the replay sender
over UDP, the simulated (PyBullet) hand and arm."""

from __future__ import annotations

import threading
from collections.abc import Iterator
from dataclasses import dataclass

import pytest

from drivers.arm.sim_arm import SimArm, SimArmConfig
from drivers.glove import bvh_file
from drivers.glove.axis_studio_glove import AxisStudioGlove, AxisStudioGloveConfig
from drivers.glove.axis_studio_sender import BvhReplaySender
from drivers.hand.sim_hand import SimHand, SimHandConfig
from mapping.default_lut import default_lookup
from operator_ui import default_cell_path, load_cell

HOME_ARM = load_cell(default_cell_path()).home_arm_positions


@dataclass
class GloveStream:
    """A replay sender on its own thread, sending to a connected receiver."""

    receiver: AxisStudioGlove
    sender: BvhReplaySender
    stop: threading.Event
    thread: threading.Thread | None = None

    def start(self, max_frames: int | None = None) -> None:
        self.thread = threading.Thread(
            target=self.sender.run, args=(self.stop, max_frames), daemon=True
        )
        self.thread.start()

    def join(self, timeout: float = 30.0) -> None:
        assert self.thread is not None
        self.thread.join(timeout)


@pytest.fixture(scope="session")
def demo_bvh() -> bvh_file.BvhFile:
    return bvh_file.read(bvh_file.default_demo_bvh_path())


@pytest.fixture(scope="session")
def lookup():
    return default_lookup()


@pytest.fixture
def glove_stream(demo_bvh) -> Iterator[GloveStream]:
    receiver = AxisStudioGlove(AxisStudioGloveConfig(host="127.0.0.1", port=0))
    receiver.connect()
    host, port = receiver.address
    stream = GloveStream(
        receiver, BvhReplaySender(demo_bvh, host, port, speed=2.0), threading.Event()
    )
    yield stream
    stream.stop.set()
    if stream.thread is not None:
        stream.thread.join(5.0)
    receiver.disconnect()


@pytest.fixture
def sim_hand() -> Iterator[SimHand]:
    hand = SimHand(SimHandConfig(full_stroke_s=0.5))
    hand.connect()
    yield hand
    hand.disconnect()


@pytest.fixture
def sim_arm() -> Iterator[SimArm]:
    arm = SimArm(SimArmConfig(initial_positions=HOME_ARM))
    arm.connect()
    yield arm
    arm.disconnect()
