"""What a teleoperation loop's drivers took: the last `history` commands as WrittenCommand
records, the arm's count, and each command's latencies by stage (server/teleop/latency.py)."""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from server.teleop.arm_writer import ArmSetpoint
from server.teleop.hand_writer import HandWritten
from server.teleop.latency import LatencyLog
from server.teleop.records import WrittenCommand


@dataclass(frozen=True)
class HandDecision:
    """Where a hand command came from: the cycle's trigger ("glove", "camera", "watchdog"), its
    stage timings, the triggering input's stamp, the safety step's duration (perf s), when it
    was decided (clock s) and the stamps of its inputs (clock s)."""

    trigger: str
    timings: dict[str, float]
    input_stamp: float | None
    safety_s: float
    decided_at: float
    cycle_stamp: float
    glove_stamp: float | None
    camera_stamp: float | None


class CommandLog:
    """Appended to by the control cycle (hand) and the arm writer's thread (arm)."""

    def __init__(self, history: int, latency: LatencyLog) -> None:
        self.commands: deque[WrittenCommand] = deque(maxlen=history)
        self.latency = latency
        self.arm_commands = 0

    def hand_written(
        self, written: HandWritten, pulses: tuple[int, ...], decision: HandDecision
    ) -> None:
        """The hand driver took `pulses`; a glove cycle's latencies are logged."""
        self.commands.append(
            WrittenCommand(
                decision.decided_at,
                written.sent_at,
                written.written_at,
                None,
                pulses,
                decision.glove_stamp,
                decision.camera_stamp,
                decision.cycle_stamp,
            )  # fmt: skip
        )
        if decision.trigger == "glove" and decision.input_stamp is not None:
            self.latency.record_all(decision.timings)
            self.latency.record("safety", decision.safety_s)
            self.latency.record("hand_write", written.write_s)
            self.latency.record("glove_to_hand", written.written_at - decision.input_stamp)

    def arm_written(
        self, setpoint: ArmSetpoint, write_s: float, sent_at: float, written_at: float
    ) -> None:
        """The arm writer sent `setpoint` (on its thread); a camera point's latencies are logged."""
        self.arm_commands += 1
        self.commands.append(
            WrittenCommand(
                setpoint.decided_at,
                sent_at,
                written_at,
                setpoint.q,
                None,
                None,
                setpoint.camera_stamp,
                setpoint.input_stamp,
            )  # fmt: skip
        )
        if setpoint.timings and setpoint.camera_stamp is not None:
            self.latency.record_all(setpoint.timings)
            self.latency.record("arm_write", write_s)
            self.latency.record("camera_to_arm", written_at - setpoint.camera_stamp)
