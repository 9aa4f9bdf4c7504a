"""Arm driver for a Yaskawa controller running MotoROS1 (simple_message over TCP).

The driver is three parts, as the controller has them: the motion link (requests and replies,
drivers/arm/motoros_link.py), the state reader (pushed feedback and status,
drivers/arm/motoros_state.py) and the trajectory streamer (points, timing, BUSY retries,
drivers/arm/motoros_streamer.py). `MotorosArm` ties them into an ArmDriver.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from typing import Any

from drivers.arm.arm import ArmDriver, ArmState, JointTarget
from drivers.arm.motoros_config import LinkCounters, MotorosConfig, MotorosLinkStats
from drivers.arm.motoros_link import MotionLink
from drivers.arm.motoros_protocol import Command, Result, describe_result
from drivers.arm.motoros_state import StateReader
from drivers.arm.motoros_streamer import TrajectoryStreamer
from drivers.errors import DriverError
from drivers.registry import register
from sim.arm_limits import JointLimits

logger = logging.getLogger(__name__)

__all__ = ["MotorosArm", "MotorosConfig", "MotorosLinkStats", "build_motoros_arm"]


@register("arm", "motoros")
def build_motoros_arm(config: Mapping[str, Any]) -> MotorosArm:
    """Registry factory: `{"type": "motoros", "host": ..., ...}` (see MotorosConfig)."""
    return MotorosArm(MotorosConfig.from_mapping(config))


class MotorosArm(ArmDriver):
    """One control group of a MotoROS1 controller, streamed point by point.

    State port: a thread keeps the latest JOINT_FEEDBACK of `group` and ROBOT_STATUS with
    their monotonic reception stamps, and reconnects with backoff if the link drops. Motion
    port: synchronous requests; a lost link, a missing or garbled reply latches a fault (the
    socket is closed, which makes MotoROS stop motion) until `reconnect()`. The first target
    of a trajectory enables motion (CHECK_MOTION_READY / START_TRAJ_MODE, if `auto_enable`)
    and sends sequence 0 at the current position; BUSY replies are retried until
    `busy_timeout` or the target's `deadline`, so `send_joint_target` blocks while the
    controller is busy (backpressure). Targets with NaN/inf, outside the limits, too fast, past
    their deadline, or sent while the feedback is older than `max_feedback_age`, an alarm is
    active or the driver is halted raise DriverError and send nothing.

    Velocities are backward finite differences, so the arm reaches each point still moving;
    for smooth streaming give `time_from_start = trajectory_time + stream period` so segments
    abut (automatic timing picks the shortest segment, and the arm waits between sparse
    targets). `halt()` sends STOP_MOTION and refuses targets until `resume()`.
    """

    def __init__(self, config: MotorosConfig) -> None:
        self.config = config
        self._counters = LinkCounters()
        self._link = MotionLink(config, self._counters)
        self._state = StateReader(config, self._counters)
        self._streamer = TrajectoryStreamer(
            config, self._link, self._state, self._counters, lambda: self.halted
        )

    # -- ArmDriver -------------------------------------------------------------------------

    @property
    def limits(self) -> JointLimits:
        return self.config.limits

    @property
    def is_connected(self) -> bool:
        return self._link.is_open and self._state.alive

    @property
    def trajectory_time(self) -> float:
        return self._streamer.trajectory_time

    @property
    def fault(self) -> str | None:
        """Why the motion link is faulted, or None."""
        return self._link.fault

    @property
    def stats(self) -> MotorosLinkStats:
        """Link counters (garbled bytes, BUSY retries, reconnects, ...)."""
        return self._counters.snapshot()

    def connect(self) -> None:
        if self.is_connected:
            return
        self._shutdown()
        cfg = self.config
        try:
            self._state.start()
            self._link.open()
            self._streamer.reset()
            self._link.command(Command.CHECK_MOTION_READY)
            self._state.wait_for_feedback(after=0.0, timeout=cfg.connect_timeout)
        except DriverError as e:
            self._shutdown()
            raise DriverError(
                f"cannot connect to MotoROS at {cfg.host} ({e}); check host, ports and "
                f"byte_order={cfg.byte_order!r}"
            ) from e
        logger.info("connected to MotoROS at %s (group %d)", cfg.host, cfg.group)

    def disconnect(self) -> None:
        with self._link.lock:
            if self._link.is_open:
                commands = [Command.STOP_MOTION, Command.STOP_TRAJ_MODE]
                if self.config.servo_off_on_disconnect:
                    commands.append(Command.STOP_SERVOS)
                for command in commands:
                    try:
                        reply = self._link.command(command)
                    except DriverError as e:
                        logger.warning("disconnect: %s failed: %s", command.name, e)
                        break
                    if reply.result != Result.SUCCESS:
                        logger.warning(
                            "disconnect: %s answered %s",
                            command.name,
                            describe_result(reply.result, reply.subcode),
                        )
            self._shutdown()
        logger.info("disconnected from MotoROS at %s", self.config.host)

    def read_state(self) -> ArmState:
        return self._state.read()

    def send_joint_target(self, target: JointTarget) -> None:
        self._streamer.send(target)

    def stop(self) -> None:
        self._streamer.stop()

    def _halt_motion(self) -> None:
        self._streamer.wake()
        try:
            self._streamer.stop()
        except DriverError as e:  # the link is gone: its closed socket stops MotoROS motion
            logger.error("halt: STOP_MOTION failed: %s", e)

    def _resume_motion(self) -> None:
        self._streamer.clear_abort()

    # -- MotoROS extras --------------------------------------------------------------------

    def enable(self) -> None:
        """Make the controller ready for motion (START_TRAJ_MODE also switches servos on)."""
        self._streamer.enable()

    def reset_alarm(self) -> None:
        """Ask the controller to reset its alarm (RESET_ALARM); raise DriverError if refused."""
        with self._link.lock:
            reply = self._link.command(Command.RESET_ALARM)
            if reply.result != Result.SUCCESS:
                raise DriverError(
                    f"RESET_ALARM refused: {describe_result(reply.result, reply.subcode)}"
                )

    def reconnect(self) -> None:
        """Reopen the motion link and clear a latched fault."""
        with self._link.lock:
            self._link.open()
            self._streamer.reset()
            self._link.command(Command.CHECK_MOTION_READY)
        logger.info("motion link to %s reopened", self.config.host)

    def wait_for_state(self, after: float, timeout: float) -> ArmState:
        """State once joint feedback stamped after `after` (monotonic s) arrives.

        Raise DriverError if none arrives within `timeout` s.
        """
        return self._state.wait_for_feedback(after, timeout)

    def _shutdown(self) -> None:
        self._streamer.reset()
        self._link.close()
        self._state.stop()
