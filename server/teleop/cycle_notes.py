"""What one control cycle did, gathered while a recorder listens, and the CycleSample it makes."""

from __future__ import annotations

from server.teleop.records import CycleSample, HandInput
from server.teleop.wrist_channel import ArmInput


class CycleNotes:
    """The running cycle's commands, measurements and stage timings (only kept while a sink is
    set)."""

    __slots__ = ("arm_command", "hand_command", "arm_measured", "hand_measured", "stages")

    def __init__(self) -> None:
        self.arm_command = self.hand_command = self.arm_measured = self.hand_measured = None
        self.stages: dict[str, float] = {}  # measured in the cycle (safety, hand write, ...)

    def sample(
        self,
        at: float,
        trigger: str,
        hand_in: HandInput | None,
        arm_in: ArmInput | None,
        wrist_observation: object | None,
        hold_reason: str | None,
        timings: dict[str, float],
    ) -> CycleSample:
        """The cycle at `at` (clock s) as recorded: `hold_reason` None if it moved."""
        stages = {**timings, **self.stages} if self.stages else timings
        return CycleSample(
            at,
            trigger,
            hand_in.frame if hand_in else None,
            wrist_observation,
            self.arm_command,
            self.hand_command,
            self.arm_measured,
            self.hand_measured,
            hold_reason,
            stages,
            hand_in.stamp if hand_in else None,
            arm_in.stamp if arm_in else None,
        )
