"""What the teleoperation loop records: written commands, holds, its status."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class HandInput:
    """The glove channel's latest result: pulses (eq. 3) from one glove frame."""

    pulses: tuple[int, ...]
    stamp: float  # glove frame received (monotonic s)
    frame_index: int


@dataclass(frozen=True)
class WrittenCommand:
    """One command sent to a driver, with the stamps of the inputs it was built from (monotonic
    s): `decided_at` is the safety check's clock, `sent_at` when the driver call began (the
    input's age is checked there), `written_at` when it returned."""

    decided_at: float
    sent_at: float
    written_at: float
    arm: tuple[float, ...] | None
    hand: tuple[int, ...] | None
    glove_stamp: float | None
    camera_stamp: float | None
    input_stamp: float | None = None  # oldest input of the deciding cycle


@dataclass(frozen=True)
class HoldRecord:
    """The loop started holding at `at` (monotonic s) for `reason` (a safety EventKind value);
    `input_stamp` is the stamp of the newest input it had then (-inf if none)."""

    at: float
    reason: str
    input_stamp: float


@dataclass(frozen=True)
class TeleopStatus:
    running: bool
    channels: tuple[str, ...]
    moving: bool
    hold_reason: str | None
    deadman: bool
    estop_latched: bool
    fault: str | None
    clutch_engaged: bool
    arm_reason: str
    cycles: int
    arm_commands: int
    hand_commands: int
    rejected_glove_frames: int
    stale_at_write: int
    safety_counts: dict[str, int]

    def as_dict(self) -> dict[str, Any]:
        return dict(self.__dict__, channels=list(self.channels))
