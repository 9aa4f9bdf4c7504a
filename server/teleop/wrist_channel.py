"""Wrist observation -> workspace map (clutch, scaling) -> IK -> arm joint target."""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from numpy.typing import NDArray


class WristObservationLike(Protocol):
    stamp: float
    camera_T_wrist: NDArray[np.float64]
    timings: dict[str, float]


class WorkspaceLike(Protocol):
    @property
    def is_engaged(self) -> bool: ...
    def engage(self, camera_T_wrist: NDArray, base_T_palm_now: NDArray) -> None: ...
    def disengage(self) -> None: ...
    def target(self, camera_T_wrist: NDArray) -> NDArray[np.float64] | None: ...


class IKResultLike(Protocol):
    q: tuple[float, ...]
    reachable: bool
    reason: str


class IKLike(Protocol):
    def solve(self, base_T_target: NDArray, q_seed: Sequence[float]) -> IKResultLike: ...


@dataclass(frozen=True)
class ArmInput:
    """The arm channel's latest result for one camera frame.

    `q` is None when there is nothing to follow (clutch released, target unreachable): the arm
    then holds while the rest of the loop runs. `stamp` is the frame's capture time.
    """

    q: tuple[float, ...] | None
    stamp: float
    frame_index: int
    reason: str = ""
    timings: dict[str, float] = field(default_factory=dict)


class WristFollower(Protocol):
    """What the loop asks of a wrist channel: this module's WristChannel, or the one that runs in
    the tracking process (server/teleop/tracking_process.py: ChildWristChannel)."""

    outcomes: Counter[str]

    @property
    def clutch_engaged(self) -> bool: ...
    def engage_clutch(self) -> None: ...
    def release_clutch(self) -> None: ...
    def follow(
        self, observation: WristObservationLike, q_measured: Sequence[float] | None
    ) -> ArmInput: ...


@dataclass(frozen=True)
class WristChannelParts:
    """What a WristChannel is built from, picklable: the tracking process builds its channel
    from these in the child (server/teleop/tracking_process.py)."""

    workspace: WorkspaceLike
    ik: IKLike
    base_T_palm: Callable[[Sequence[float]], NDArray[np.float64]]
    max_joint_jump: float = 0.5

    def build(self) -> WristChannel:
        return WristChannel(self.workspace, self.ik, self.base_T_palm, self.max_joint_jump)


class WristChannel:
    """Turns wrist observations into arm targets; the clutch engages on the next observation."""

    def __init__(
        self,
        workspace: WorkspaceLike,
        ik: IKLike,
        base_T_palm: Callable[[Sequence[float]], NDArray[np.float64]],
        max_joint_jump: float = 0.5,
    ) -> None:
        """`max_joint_jump` (rad): a solution farther than this from the previous one on any
        joint (an IK restart landing on another arm configuration) is not followed."""
        self.max_joint_jump = max_joint_jump
        self.workspace = workspace
        self.ik = ik
        self._base_T_palm = base_T_palm
        self._lock = threading.Lock()
        self._engage_requested = False
        self._seed: tuple[float, ...] | None = None
        self.outcomes: Counter[str] = Counter()

    def engage_clutch(self) -> None:
        """Start following the wrist from its next tracked pose (no jump: relative motion)."""
        with self._lock:
            self._engage_requested = True

    def release_clutch(self) -> None:
        with self._lock:
            self._engage_requested = False
            self.workspace.disengage()

    @property
    def clutch_engaged(self) -> bool:
        return bool(self.workspace.is_engaged)

    def follow(
        self, observation: WristObservationLike, q_measured: Sequence[float] | None
    ) -> ArmInput:
        """The arm target for one observation (q None when there is nothing to follow)."""
        frame_index = int(getattr(observation, "frame_index", -1))
        timings = dict(observation.timings)
        started = time.perf_counter()
        with self._lock:
            engage = self._engage_requested and q_measured is not None
            if engage:
                self._engage_requested = False
        if engage:
            self.workspace.engage(observation.camera_T_wrist, self._base_T_palm(q_measured))
            self._seed = tuple(q_measured)
        target = self.workspace.target(observation.camera_T_wrist)
        timings["workspace"] = time.perf_counter() - started
        if target is None:
            self.outcomes["clutch_released"] += 1
            return ArmInput(None, observation.stamp, frame_index, "clutch released", timings)
        seed = self._seed if self._seed is not None else q_measured
        if seed is None:
            self.outcomes["no_seed"] += 1
            return ArmInput(None, observation.stamp, frame_index, "no arm state", timings)
        started = time.perf_counter()
        result = self.ik.solve(target, seed)
        timings["ik"] = time.perf_counter() - started
        if not result.reachable:
            self.outcomes["unreachable"] += 1
            reason = f"target unreachable: {result.reason}"
            return ArmInput(None, observation.stamp, frame_index, reason, timings)
        jump = float(np.max(np.abs(np.subtract(result.q, seed))))
        if jump > self.max_joint_jump:
            self.outcomes["configuration_jump"] += 1
            reason = f"IK solution {jump:.2f} rad from the current configuration (not followed)"
            return ArmInput(None, observation.stamp, frame_index, reason, timings)
        self._seed = tuple(result.q)
        self.outcomes["target"] += 1
        return ArmInput(tuple(result.q), observation.stamp, frame_index, "", timings)
