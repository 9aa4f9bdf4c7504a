"""The tracking process's side (server/teleop/tracking_process.py starts it): camera driver ->
WristTracker (-> wrist channel), each observation sent through the pipe.

The parent's messages: STOP, ("q", joints) the arm's measured joints, ("engage", None) and
("release", None) the clutch. The child's: ("ready" | "error", detail) once, then
("observation", observation) or, with a channel, ("observation", (observation, Followed)),
("frame", (stamp, camera_index, jpeg)) while recording and ("rejections", counts).
"""

from __future__ import annotations

import os
import time
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drivers import build_driver
from server.teleop.core_reservation import favour_threads_started_since, thread_ids
from server.teleop.wrist_channel import ArmInput, WristChannel, WristChannelParts
from server.teleop.wrist_source import InProcessWristSource

STOP = "stop"


def _warm_up(tracker: Any, size: tuple[int, int], frames: int = 3) -> None:
    """Run the model on blank frames (its first inferences are several times slower)."""
    import numpy as np

    from drivers.camera.camera import CameraFrame

    blank = np.zeros((size[1], size[0], 3), np.uint8)
    for i in range(frames):
        tracker.process(CameraFrame(image=blank, frame_index=-1 - i, stamp=time.monotonic()))
    tracker.rejections.clear()
    tracker.reset()


@dataclass(frozen=True)
class Followed:
    """What the child's wrist channel made of one observation (sent with it)."""

    arm_input: ArmInput | None
    error: str | None  # the channel refused the observation (ValueError: a non-finite pose)
    clutch_engaged: bool
    outcomes: dict[str, int]
    sequence: int  # observations the channel has followed, this one included


class _ChildCommands:
    """The parent's messages to the child: stop, the measured joints, the clutch."""

    def __init__(self, conn: Any, channel: WristChannel | None) -> None:
        self.conn, self.channel = conn, channel
        self.q_measured: tuple[float, ...] | None = None

    def take(self) -> bool:
        """Apply every message waiting; False once the parent asked to stop."""
        while self.conn.poll(0):
            message = self.conn.recv()
            if message == STOP:
                return False
            kind, payload = message
            if self.channel is None:
                continue
            if kind == "q":
                self.q_measured = payload
            elif kind == "engage":
                self.channel.engage_clutch()
            elif kind == "release":
                self.channel.release_clutch()
        return True


def _follow(
    channel: WristChannel, observation: Any, q: tuple[float, ...] | None, sequence: int
) -> Followed:
    arm_input, error = None, None
    try:
        arm_input = channel.follow(observation, q)
    except ValueError as e:
        error = str(e)
    return Followed(arm_input, error, channel.clutch_engaged, dict(channel.outcomes), sequence)


def tracking_worker(conn, camera_config: Mapping[str, Any], intrinsics, tracker_config,
                     cpu: int | None, frames: Any = None,
                     channel_parts: WristChannelParts | None = None) -> None:  # fmt: skip
    from mapping.wrist_tracker import WristTracker

    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    try:
        tracker = WristTracker(intrinsics, tracker_config)
        _warm_up(tracker, intrinsics.image_size)
        channel = channel_parts.build() if channel_parts is not None else None
        camera = build_driver("camera", camera_config)
        model_threads = thread_ids()
        camera.connect()  # after the model is loaded: no backlog of old frames at the start
        if cpu is not None:  # one core for both: a due frame's capture goes first
            favour_threads_started_since(model_threads)
    except Exception as e:  # reported to the parent, which raises it as a DriverError
        conn.send(("error", f"{type(e).__name__}: {e}"))
        return
    conn.send(("ready", None))
    source = InProcessWristSource(camera, tracker, frames)
    source.on_frame = lambda *frame: conn.send(("frame", frame))
    commands = _ChildCommands(conn, channel)
    sent: Counter[str] = Counter()
    followed = 0
    try:
        while commands.take():
            observation = source.next_observation(0.1)
            if observation is None:
                if tracker.rejections != sent:
                    sent = Counter(tracker.rejections)
                    conn.send(("rejections", dict(sent)))
                continue
            commands.take()  # an engage or newer joints sent while the frame was tracked
            if channel is None:
                conn.send(("observation", observation))
            else:
                followed += 1
                result = _follow(channel, observation, commands.q_measured, followed)
                conn.send(("observation", (observation, result)))
    except (BrokenPipeError, EOFError):
        pass
    finally:
        tracker.close()
        camera.disconnect()
