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
    frame: Any = None  # the GloveFrame it came from (for recording)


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
class CycleSample:
    """What one control cycle saw and did, for recording (server/demos/). Built on the cycle's
    thread from references only; turned into a record off it.

    `at`: the cycle's clock (monotonic s); `trigger`: "glove", "camera" or "watchdog";
    `glove`: the newest GloveFrame (or None); `wrist`: the newest wrist observation (or None);
    `arm_command` (7,) rad: the setpoint approved this cycle (camera cycles) or None;
    `hand_command` (7,) pulses: written this cycle or None; `arm_measured` (7,) rad and
    `hand_measured` (7,) pulses when the cycle read them; `hold`: the hold reason or None when
    moving; `timings`: stage durations (s, names in server/teleop/latency.py); `glove_stamp`,
    `camera_stamp`: the inputs' stamps (monotonic s).
    """

    at: float
    trigger: str
    glove: Any
    wrist: Any
    arm_command: tuple[float, ...] | None
    hand_command: tuple[int, ...] | None
    arm_measured: tuple[float, ...] | None
    hand_measured: tuple[int, ...] | None
    hold: str | None
    timings: dict[str, float]
    glove_stamp: float | None
    camera_stamp: float | None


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
