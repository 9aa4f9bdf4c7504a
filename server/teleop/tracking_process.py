"""The camera path in a child process: camera driver -> WristTracker (-> wrist channel).

The child (server/teleop/tracking_worker.py; pinned to its own core when the machine has more
than one, which this process's threads then leave to it: server/teleop/core_reservation.py)
runs the camera driver and the tracker, and sends each observation through a pipe. The landmark
model then neither competes for the GIL with the control loop nor shares its core: on 2 cores
it took ~14 ms per 640x480 frame pinned, ~31 ms sharing the process with a busy Python thread.

With `channel` (WristChannelParts), the child also runs the wrist channel (workspace map, clutch,
IK) and sends each observation with the arm target it gave; the parent's loop uses
`TrackingProcess.channel` (a ChildWristChannel) as its wrist channel, so no IK runs beside the
glove path in the loop's process. The child follows with the arm's measured joints the parent
last sent (after every observation: at most one frame old) and engages the clutch on the first
observation after the parent asked.

Observation stamps are time.monotonic() (CLOCK_MONOTONIC), the same clock in both processes.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import threading
import time
from collections import Counter
from collections.abc import Callable, Mapping, Sequence
from typing import Any

from drivers.errors import DriverError
from server.teleop.core_reservation import CoreReservation
from server.teleop.tracking_worker import STOP, Followed, tracking_worker
from server.teleop.wrist_channel import ArmInput, WristChannelParts

logger = logging.getLogger(__name__)


def tracking_cpu() -> int | None:
    """The core the tracking process is pinned to: the last one, if there are several."""
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
    return cores[-1] if len(cores) > 1 else None


class TrackingProcess:
    """Camera driver (from its registry config) + WristTracker (+ wrist channel) in a child
    process."""

    def __init__(
        self,
        camera_config: Mapping[str, Any],
        intrinsics: Any,
        tracker_config: Any = None,
        cpu: int | None = -1,
        start_timeout: float = 60.0,
        frames: Any = None,
        channel: WristChannelParts | None = None,
        reserve_core: bool = True,
    ) -> None:
        """`cpu`: core to pin the child to; -1 = `tracking_cpu()`, None = no pinning;
        `reserve_core`: while the child runs on it, keep this process's threads off that core
        (server/teleop/core_reservation.py).
        `frames` (server.teleop.frames.FrameSampling): also send downsampled camera frames,
        handed to `on_frame(stamp, camera_index, jpeg)` when set (recording).
        `channel`: run the wrist channel in the child too (`self.channel` is then its proxy)."""
        self.frames = frames
        self.on_frame: Callable[[float, int, bytes], None] | None = None
        self.camera_config = dict(camera_config)
        self.intrinsics, self.tracker_config = intrinsics, tracker_config
        self.cpu = tracking_cpu() if cpu == -1 else cpu
        self.start_timeout = start_timeout
        self.rejections: Counter[str] = Counter()
        self.superseded = 0  # observations dropped because a newer one was already queued
        self._channel_parts = channel
        self.channel = ChildWristChannel(self) if channel is not None else None
        self._followed: tuple[Any, Followed] | None = None  # the newest observation's
        self._process: mp.process.BaseProcess | None = None
        self._conn = None
        self._send_lock = threading.Lock()
        self.core = CoreReservation() if reserve_core else None

    @property
    def channel_parts(self) -> WristChannelParts | None:
        """What the child builds its wrist channel from (None: it runs none)."""
        return self._channel_parts

    def start(self) -> None:
        if self._process is not None:
            return
        context = mp.get_context("spawn")
        parent, child = context.Pipe()
        args = (child, self.camera_config, self.intrinsics, self.tracker_config, self.cpu,
                self.frames, self._channel_parts)  # fmt: skip
        process = context.Process(target=tracking_worker, args=args, daemon=True,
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
        if self.core is not None and self.cpu is not None:
            self.core.reserve(self.cpu)
        logger.info("wrist tracking process %d started (cpu %s)", process.pid, self.cpu)

    def stop(self) -> None:
        if self._process is None:
            return
        self.send(STOP)
        self._process.join(timeout=5.0)
        if self._process.is_alive():
            self._process.kill()
        self._conn.close()
        self._process = self._conn = None
        if self.core is not None:
            self.core.release()

    def __enter__(self) -> TrackingProcess:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def send(self, message: Any) -> None:
        """A message to the child (any thread; dropped if it is not running)."""
        with self._send_lock:
            if self._conn is None:
                return
            try:
                self._conn.send(message)
            except (BrokenPipeError, OSError):
                pass  # the child ended: next_observation reports it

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
                if self.channel is not None:
                    self._followed = payload
                    payload = payload[0]
                newest = payload
            elif kind == "frame":
                on_frame = self.on_frame
                if on_frame is not None:
                    on_frame(*payload)
            elif kind == "rejections":
                self.rejections = Counter(payload)

    def followed(self, observation: Any) -> Followed:
        """What the child's wrist channel made of `observation` (the newest one returned)."""
        followed = self._followed
        if followed is None or followed[0] is not observation:
            raise DriverError("no wrist channel result for this observation")
        return followed[1]


class ChildWristChannel:
    """The wrist channel running in the tracking process, as the loop sees it (the
    WristChannel interface the loop and the service use)."""

    def __init__(self, process: TrackingProcess) -> None:
        self._process = process
        self._engaged = False
        self.outcomes: Counter[str] = Counter()

    def engage_clutch(self) -> None:
        """Start following the wrist from a tracked pose after the next one (relative motion)."""
        self._process.send(("engage", None))

    def release_clutch(self) -> None:
        self._process.send(("release", None))
        self._engaged = False

    @property
    def clutch_engaged(self) -> bool:
        """As of the newest observation."""
        return self._engaged

    def follow(self, observation: Any, q_measured: Sequence[float] | None) -> ArmInput:
        """The arm target the child computed for `observation`; `q_measured` goes to the child
        for the next frames (the clutch's anchor, the IK's seed before its first solution)."""
        if q_measured is not None:
            self._process.send(("q", tuple(float(v) for v in q_measured)))
        followed = self._process.followed(observation)
        self._engaged = followed.clutch_engaged
        self.outcomes = Counter(followed.outcomes)
        if followed.error is not None:
            raise ValueError(followed.error)
        assert followed.arm_input is not None
        return followed.arm_input
