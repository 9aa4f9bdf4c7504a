"""Simulated SDA5F arm: velocity-limited joint segments, a PyBullet model on its own thread."""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drivers.arm.arm import ArmDriver, ArmState, JointTarget
from drivers.arm.limit_checks import check_positions, check_velocities
from drivers.arm.trajectory_player import JointSegment, TrajectoryPlayer
from drivers.device import check_deadline
from drivers.errors import DriverConfigError, DriverError
from drivers.rate_loop import run_at_rate
from drivers.registry import register, reject_unknown_keys
from drivers.sim_device import SimModelThread
from sim.arm_limits import SDA5F_JOINT_NAMES, SDA5F_LIMITS, JointLimits
from sim.physics_scene import pybullet  # imported there with its C banner silenced
from sim.transforms import Matrix4, se3_from_pybullet

logger = logging.getLogger(__name__)

TOOL0_LINK = "tool0"  # sim/arm_chain.py TOOL0_LINK (drivers import no sim models)


def _limits_from_mapping(value: Mapping[str, Any]) -> JointLimits:
    try:
        return JointLimits(
            names=tuple(value.get("names", SDA5F_JOINT_NAMES)),
            lower=tuple(value["lower"]),
            upper=tuple(value["upper"]),
            velocity=tuple(value["velocity"]),
        )
    except (KeyError, TypeError, ValueError) as e:
        raise DriverConfigError(
            f"sim arm limits invalid ({e}); give lower/upper (rad) and velocity (rad/s) lists"
        ) from e


@dataclass(frozen=True)
class SimArmConfig:
    """Settings of the simulated arm.

    `rate_hz`: state loop rate (100..1000 Hz). `velocity_scale` (0..1]: share of each joint's
    velocity limit used for a target without `time_from_start`; `min_segment_time` (s): the
    shortest such move. `initial_positions` (rad, default all 0): where the arm starts.
    `urdf`: arm model path (default assets/arm/sda5f.urdf). `limits`: enforced on every target
    (a JointLimits, or a mapping of lower/upper/velocity lists). `max_queued`: timed points
    accepted ahead of the one in progress.
    """

    rate_hz: float = 250.0
    velocity_scale: float = 0.5
    min_segment_time: float = 0.02
    initial_positions: tuple[float, ...] | None = None
    urdf: str | None = None
    connect_timeout: float = 5.0
    limits: JointLimits = SDA5F_LIMITS
    max_queued: int = 32

    def __post_init__(self) -> None:
        if not 100.0 <= self.rate_hz <= 1000.0:
            raise DriverConfigError(f"rate_hz {self.rate_hz!r} invalid (accepted: 100..1000 Hz)")
        if not 0.0 < self.velocity_scale <= 1.0:
            raise DriverConfigError(
                f"velocity_scale {self.velocity_scale!r} invalid (accepted: 0..1]"
            )
        if not isinstance(self.max_queued, int) or self.max_queued < 1:
            raise DriverConfigError(f"max_queued {self.max_queued!r} invalid (accepted: int >= 1)")
        for name in ("min_segment_time", "connect_timeout"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise DriverConfigError(f"{name} {value!r} invalid (accepted: a number > 0)")
        if self.initial_positions is not None:
            positions = tuple(float(q) for q in self.initial_positions)
            object.__setattr__(self, "initial_positions", positions)
            try:
                check_positions(self.limits, positions, what="initial_positions")
            except DriverError as e:
                raise DriverConfigError(str(e)) from e

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> SimArmConfig:
        """Validate a registry config mapping (without its `type` key)."""
        reject_unknown_keys(cls, config, "sim arm config")
        params = dict(config)
        if isinstance(params.get("limits"), Mapping):
            params["limits"] = _limits_from_mapping(params["limits"])
        return cls(**params)

    @property
    def urdf_path(self) -> Path:
        """The arm model to load."""
        if self.urdf is not None:
            return Path(self.urdf)
        from assets import asset_path

        return asset_path("arm", "sda5f.urdf")


@register("arm", "sim")
def build_sim_arm(config: Mapping[str, Any]) -> SimArm:
    """Registry factory: `{"type": "sim", ...}` (see SimArmConfig)."""
    return SimArm(SimArmConfig.from_mapping(config))


class SimArm(SimModelThread[ArmState], ArmDriver):
    """The SDA5F arm model in a private PyBullet DIRECT client, stepped by its own thread.

    Motion, as a controller plays it (drivers/arm/trajectory_player.py):

    * a target without `time_from_start` is "go there now": it replaces whatever is in
      progress or queued with one straight joint-space segment from the arm's position of the
      moment, lasting the time the slowest joint needs at `velocity_scale` of its limit;
    * a timed target is a trajectory point: it is queued behind the points before it and its
      segment lasts `time_from_start` minus the previous point's time (which must be positive
      and, as MotorosArm checks, slow enough for the limits from the previous point); it starts
      when the previous segment ends, or when it arrives if the arm was already at rest.

    The arm is never driven faster than its limits. The thread samples the motion at `rate_hz`,
    sets the model's joints (kinematically: no dynamics, no collisions) and reads them back
    into the latest ArmState, stamped with the sample's `time.monotonic()`. Nothing the caller
    does waits for the thread. `executed_segments()` lists what was played.

    Targets with NaN/inf or outside the limits raise DriverError and change nothing; so does a
    target past its `deadline` (TargetExpiredError) or sent while halted (MotionHaltedError).
    `stop()` holds where the arm is; `halt()` also refuses targets until `resume()`.
    `disconnect()` stops the motion where it is and ends the thread; the arm holds that
    position, keeps it across reconnects, and `read_state()` keeps returning the last state.
    """

    def __init__(self, config: SimArmConfig | None = None) -> None:
        self.config = config or SimArmConfig()
        self._what = "sim arm"
        n = self.config.limits.joint_count
        self._cond = threading.Condition()
        self._player = TrajectoryPlayer(self.config.initial_positions or (0.0,) * n)
        self._traj_active = False
        self._traj_time = 0.0
        self._last_point: tuple[float, ...] = self._player.hold
        self._state: ArmState | None = None
        self._tool0_pose: tuple[tuple[float, ...], tuple[float, ...]] | None = None
        self._init_model_thread()

    # -- ArmDriver -------------------------------------------------------------------------

    @property
    def limits(self) -> JointLimits:
        return self.config.limits

    @property
    def trajectory_time(self) -> float:
        """Trajectory time in s of the last point accepted (0 before the first, after stop())."""
        return self._traj_time if self._traj_active else 0.0

    def connect(self) -> None:
        if self.is_connected:
            return
        path = self.config.urdf_path
        self._start_model_thread(path, self.config.connect_timeout)
        logger.info("sim arm connected (%s, %.0f Hz)", path.name, self.config.rate_hz)

    def disconnect(self) -> None:
        if self._thread is None:
            return
        self.stop()
        try:  # publish the held position as the last state
            self.wait_for_state(time.monotonic(), timeout=0.5)
        except DriverError:
            pass  # the thread already stopped; the hold still applies at the next connect
        self._shutdown()
        logger.info("sim arm disconnected, holding %s", _fmt(self._player.hold))

    def read_state(self) -> ArmState:
        with self._cond:
            state = self._state
        if state is None:
            raise DriverError("sim arm has no state yet: call connect()")
        return state

    def send_joint_target(self, target: JointTarget) -> None:
        cfg, limits = self.config, self.config.limits
        if not self.is_connected:
            raise DriverError("sim arm not connected: call connect()")
        check_positions(limits, target.positions)
        q = target.positions
        tfs = target.time_from_start
        if tfs is not None and not math.isfinite(tfs):
            raise DriverError(f"time_from_start {tfs} is not finite")
        with self._cond:
            self._refuse_if_halted("target")
            check_deadline(target.deadline, "arm target")
            now = time.monotonic()
            q_now = self._player.position_at(now)
            last_t = self.trajectory_time
            if tfs is None:
                duration = max(
                    cfg.min_segment_time, limits.min_duration(q_now, q) / cfg.velocity_scale
                )
                self._player.replace(q, now, duration)
                tfs = last_t + duration
            else:
                if not tfs > last_t:
                    raise DriverError(
                        f"time_from_start {tfs} s must be after the previous point's {last_t} s"
                    )
                if self._player.queued >= cfg.max_queued:
                    raise DriverError(f"trajectory queue full ({cfg.max_queued} points)")
                duration = tfs - last_t
                reference = self._last_point if self._traj_active else q_now
                velocities = tuple((b - a) / duration for a, b in zip(reference, q, strict=True))
                check_velocities(limits, velocities, what=f"target reached in {duration:.3f} s")
                if not self._traj_active:
                    self._player.stop(now)  # a new trajectory starts where the arm is
                self._player.enqueue(q, duration, now)
            self._traj_active, self._traj_time, self._last_point = True, tfs, q
        logger.debug("target %s in %.3f s accepted", _fmt(q), duration)

    def stop(self) -> None:
        with self._cond:
            self._player.stop(time.monotonic())
            self._traj_active = False
            self._traj_time = 0.0

    def _halt_motion(self) -> None:
        self.stop()

    # -- simulation extras -----------------------------------------------------------------

    def executed_segments(self) -> list[JointSegment]:
        """The segments played so far (oldest first; the last few thousand)."""
        with self._cond:
            return self._player.executed()

    def base_T_tool0(self) -> Matrix4:
        """Pose (4x4) of the tool0 frame in the arm base frame at the latest state."""
        with self._cond:
            pose = self._tool0_pose
        if pose is None:
            raise DriverError("sim arm has no state yet: call connect()")
        return se3_from_pybullet(*pose)

    # -- internals -------------------------------------------------------------------------

    def _sample(self, t: float) -> tuple[tuple[float, ...], tuple[float, ...], bool]:
        """Positions, velocities and in-motion flag at `t`."""
        with self._cond:
            return self._player.sample(t)

    def _serve(self, client: int, body: int) -> None:
        joints, tool0 = self._model_indices(client, body)
        self._loop(client, body, joints, tool0)

    def _model_indices(self, client: int, body: int) -> tuple[list[int], int]:
        joints, tool0 = [], None
        for j in range(pybullet.getNumJoints(body, physicsClientId=client)):
            info = pybullet.getJointInfo(body, j, physicsClientId=client)
            if info[2] == pybullet.JOINT_REVOLUTE:
                joints.append(j)
            if info[12].decode() == TOOL0_LINK:
                tool0 = j
        n = self.config.limits.joint_count
        if len(joints) != n or tool0 is None:
            raise DriverError(
                f"arm model has {len(joints)} revolute joints and "
                f"{'a' if tool0 is not None else 'no'} {TOOL0_LINK!r} link "
                f"(expected {n} joints and a tool0 link)"
            )
        return joints, tool0

    def _loop(self, client: int, body: int, joints: list[int], tool0: int) -> None:
        def step(now: float) -> None:
            positions, velocities, moving = self._sample(now)
            for j, q, v in zip(joints, positions, velocities, strict=True):
                pybullet.resetJointState(body, j, q, v, physicsClientId=client)
            readback = pybullet.getJointStates(body, joints, physicsClientId=client)
            link = pybullet.getLinkState(
                body, tool0, computeForwardKinematics=True, physicsClientId=client
            )
            state = ArmState(
                positions=tuple(s[0] for s in readback),
                velocities=tuple(s[1] for s in readback),
                stamp=now,
                servo_on=True,
                in_motion=moving,
                motion_possible=True,
            )
            with self._cond:
                self._state, self._tool0_pose = state, (link[4], link[5])
                self._cond.notify_all()
            self._ready.set()

        run_at_rate(self._stop, self.config.rate_hz, step, "sim arm")


def _fmt(positions: Sequence[float]) -> str:
    return "(" + ", ".join(f"{q:.3f}" for q in positions) + ") rad"
