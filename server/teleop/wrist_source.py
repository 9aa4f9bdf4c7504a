"""Where the arm channel's wrist observations come from: camera frames -> WristTracker.

* `InProcessWristSource`: the camera driver and the tracker run on the caller's thread.
* `TrackingProcess`: the camera driver and the tracker run in a child process (pinned to its
  own core when the machine has more than one) and send each observation through a pipe. The
  landmark model then neither competes for the GIL with the control loop nor shares its core:
  on 2 cores it took ~14 ms per 640x480 frame pinned, ~31 ms sharing the process with a busy
  Python thread. Observation stamps are time.monotonic() (CLOCK_MONOTONIC), the same clock in
  both processes.

Each observation's `timings` gains "camera_pickup": frame handed out by the camera driver ->
tracker started (s).
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import time
from collections import Counter
from collections.abc import Callable, Mapping
from typing import Any, Protocol

from drivers import build_driver
from drivers.camera.camera import CameraDriver
from drivers.errors import DriverError
from server.teleop.frames import FrameTap

logger = logging.getLogger(__name__)


class Tracker(Protocol):
    rejections: Counter[str]

    def process(self, frame: Any) -> Any: ...


class WristSource(Protocol):
    rejections: Counter[str]

    def start(self) -> None: ...
    def stop(self) -> None: ...
    def next_observation(self, timeout: float) -> Any | None: ...


class InProcessWristSource:
    """Tracks frames of an (externally connected) camera driver on the calling thread."""

    def __init__(self, camera: CameraDriver, tracker: Tracker, frames: Any = None) -> None:
        """`frames` (server.teleop.frames.FrameSampling): while `on_frame(stamp, camera_index,
        jpeg)` is set (recording), every n-th camera frame goes to it, downsampled."""
        self.camera, self.tracker = camera, tracker
        self.on_frame: Callable[[float, int, bytes], None] | None = None
        self._tap = None
        if frames is not None:
            self._tap = FrameTap(frames, lambda *frame: self._send_frame(*frame))
        self._last_index: int | None = None

    def _send_frame(self, stamp: float, camera_index: int, jpeg: bytes) -> None:
        on_frame = self.on_frame
        if on_frame is not None:
            on_frame(stamp, camera_index, jpeg)

    @property
    def rejections(self) -> Counter[str]:
        return self.tracker.rejections

    def start(self) -> None:
        pass

    def stop(self) -> None:
        pass

    def next_observation(self, timeout: float) -> Any | None:
        """The observation of the next new frame; None if none came or it was not tracked."""
        try:
            frame = self.camera.wait_for_frame(timeout, self._last_index)
        except DriverError:
            return None
        self._last_index = frame.frame_index
        picked = time.monotonic()
        if self._tap is not None and self.on_frame is not None:
            self._tap(frame)
        observation = self.tracker.process(frame)
        if observation is not None:
            observation.timings["camera_pickup"] = picked - frame.stamp - frame.grab_s
        return observation


def tracking_cpu() -> int | None:
    """The core the tracking process is pinned to: the last one, if there are several."""
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    return cores[-1] if len(cores) > 1 else None


def _warm_up(tracker: Any, size: tuple[int, int], frames: int = 3) -> None:
    """Run the model on blank frames (its first inferences are several times slower)."""
    import numpy as np

    from drivers.camera.camera import CameraFrame

    blank = np.zeros((size[1], size[0], 3), np.uint8)
    for i in range(frames):
        tracker.process(CameraFrame(image=blank, frame_index=-1 - i, stamp=time.monotonic()))
    tracker.rejections.clear()
    tracker.reset()


def _tracking_worker(conn, camera_config: Mapping[str, Any], intrinsics, tracker_config,
                     cpu: int | None, frames: Any = None) -> None:  # fmt: skip
    from mapping.wrist_tracker import WristTracker

    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    try:
        tracker = WristTracker(intrinsics, tracker_config)
        _warm_up(tracker, intrinsics.image_size)
        camera = build_driver("camera", camera_config)
        camera.connect()  # after the model is loaded: no backlog of old frames at the start
    except Exception as e:  # reported to the parent, which raises it as a DriverError
        conn.send(("error", f"{type(e).__name__}: {e}"))
        return
    conn.send(("ready", None))
    source = InProcessWristSource(camera, tracker, frames)
    source.on_frame = lambda *frame: conn.send(("frame", frame))
    sent: Counter[str] = Counter()
    try:
        while not conn.poll(0):
            observation = source.next_observation(0.1)
            if observation is not None:
                conn.send(("observation", observation))
            elif tracker.rejections != sent:
                sent = Counter(tracker.rejections)
                conn.send(("rejections", dict(sent)))
    except (BrokenPipeError, EOFError):
        pass
    finally:
        tracker.close()
        camera.disconnect()


class TrackingProcess:
    """Camera driver (from its registry config) + WristTracker in a child process."""

    def __init__(
        self,
        camera_config: Mapping[str, Any],
        intrinsics: Any,
        tracker_config: Any = None,
        cpu: int | None = -1,
        start_timeout: float = 60.0,
        frames: Any = None,
    ) -> None:
        """`cpu`: core to pin the child to; -1 = `tracking_cpu()`, None = no pinning.
        `frames` (server.teleop.frames.FrameSampling): also send downsampled camera frames,
        handed to `on_frame(stamp, camera_index, jpeg)` when set (recording)."""
        self.frames = frames
        self.on_frame: Callable[[float, int, bytes], None] | None = None
        self.camera_config = dict(camera_config)
        self.intrinsics, self.tracker_config = intrinsics, tracker_config
        self.cpu = tracking_cpu() if cpu == -1 else cpu
        self.start_timeout = start_timeout
        self.rejections: Counter[str] = Counter()
        self.superseded = 0  # observations dropped because a newer one was already queued
        self._process: mp.process.BaseProcess | None = None
        self._conn = None

    def start(self) -> None:
        if self._process is not None:
            return
        context = mp.get_context("spawn")
        parent, child = context.Pipe()
        args = (child, self.camera_config, self.intrinsics, self.tracker_config, self.cpu,
                self.frames)  # fmt: skip
        process = context.Process(target=_tracking_worker, args=args, daemon=True,
                                  name="wrist-tracking")  # fmt: skip
        process.start()
        child.close()
        if not parent.poll(self.start_timeout):
            process.kill()
            raise DriverError(f"wrist tracking process not ready within {self.start_timeout} s")
        kind, detail = parent.recv()
        if kind != "ready":
            process.join(timeout=5.0)
            raise DriverError(f"wrist tracking process failed to start: {detail}")
        self._process, self._conn = process, parent
        logger.info("wrist tracking process %d started (cpu %s)", process.pid, self.cpu)

    def stop(self) -> None:
        if self._process is None:
            return
        try:
            self._conn.send("stop")
        except (BrokenPipeError, OSError):
            pass
        self._process.join(timeout=5.0)
        if self._process.is_alive():
            self._process.kill()
        self._conn.close()
        self._process = self._conn = None

    def __enter__(self) -> TrackingProcess:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def next_observation(self, timeout: float) -> Any | None:
        """The newest observation from the child (older queued ones are dropped and counted),
        or None after `timeout` s without one."""
        if self._conn is None:
            raise DriverError("wrist tracking process not started")
        deadline = time.monotonic() + timeout
        newest = None
        while True:
            wait = 0.0 if newest is not None else max(0.0, deadline - time.monotonic())
            try:
                if not self._conn.poll(wait):
                    return newest
                kind, payload = self._conn.recv()
            except (EOFError, OSError) as e:
                raise DriverError(f"wrist tracking process ended: {e}") from e
            if kind == "observation":
                if newest is not None:
                    self.superseded += 1
                newest = payload
            elif kind == "frame":
                on_frame = self.on_frame
                if on_frame is not None:
                    on_frame(*payload)
            elif kind == "rejections":
                self.rejections = Counter(payload)
