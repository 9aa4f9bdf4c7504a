"""Abstract hand driver, the pulse command of eq. 3 and the measured hand state."""

from __future__ import annotations

import abc
import numbers
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field, fields

from drivers.device import MotionDevice
from drivers.errors import DriverError

# Actuation vector u of eq. 3, in this order.
ACTUATOR_NAMES: tuple[str, ...] = (
    "thumb_flex",
    "index_flex",
    "middle_flex",
    "ring_flex",
    "pinky_flex",
    "thumb_yaw",
    "thumb_roll",
)

FLEXION_RANGE: tuple[int, int] = (0, 3000)
THUMB_YAW_RANGE: tuple[int, int] = (0, 1500)
THUMB_ROLL_RANGE: tuple[int, int] = (0, 1500)


def _is_int(value: object) -> bool:
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


class PulseCommandError(DriverError, ValueError):
    """A pulse command is malformed: not 7 integers, or a value outside its actuator's range."""


@dataclass(frozen=True)
class PulseRanges:
    """Accepted `(min, max)` pulses per actuator (inclusive), in ACTUATOR_NAMES order."""

    limits: tuple[tuple[int, int], ...]

    def __post_init__(self) -> None:
        if len(self.limits) != len(ACTUATOR_NAMES):
            raise PulseCommandError(
                f"pulse ranges need {len(ACTUATOR_NAMES)} (min, max) pairs "
                f"({', '.join(ACTUATOR_NAMES)}), got {len(self.limits)}"
            )
        for name, (low, high) in zip(ACTUATOR_NAMES, self.limits, strict=True):
            if not (_is_int(low) and _is_int(high)) or low >= high:
                raise PulseCommandError(
                    f"pulse range of {name} must be two integers min < max, got ({low!r}, {high!r})"
                )

    def of(self, name: str) -> tuple[int, int]:
        """The `(min, max)` pulse range of actuator `name`."""
        return self.limits[ACTUATOR_NAMES.index(name)]

    def check(self, values: Sequence[int]) -> None:
        """Raise PulseCommandError naming the first actuator whose value is outside its range."""
        for name, value, (low, high) in zip(ACTUATOR_NAMES, values, self.limits, strict=True):
            if not low <= value <= high:
                raise PulseCommandError(
                    f"{name} = {value} pulses is out of range (accepted {low}..{high})"
                )


DEFAULT_PULSE_RANGES = PulseRanges((FLEXION_RANGE,) * 5 + (THUMB_YAW_RANGE, THUMB_ROLL_RANGE))


@dataclass(frozen=True)
class PulseCommand:
    """Target actuator positions u (eq. 3), integer pulses; 0 is the open hand.

    Validated on construction against `ranges` (default: flexion 0..3000, thumb yaw and roll
    0..1500). A driver checks it again against the ranges of its own register map.
    `deadline` (time.monotonic() s, optional): the command must not reach the hand after it; a
    driver that queues commands checks it again right before writing, and before every retry.
    """

    thumb_flex: int
    index_flex: int
    middle_flex: int
    ring_flex: int
    pinky_flex: int
    thumb_yaw: int
    thumb_roll: int
    ranges: PulseRanges = field(default=DEFAULT_PULSE_RANGES, compare=False, repr=False)
    deadline: float | None = field(default=None, compare=False, repr=False)

    def __post_init__(self) -> None:
        for name in ACTUATOR_NAMES:
            value = getattr(self, name)
            if not _is_int(value):
                raise PulseCommandError(
                    f"{name} must be an integer number of pulses, got {value!r} "
                    f"({type(value).__name__})"
                )
            object.__setattr__(self, name, int(value))
        self.ranges.check(self.as_tuple())

    @classmethod
    def from_sequence(
        cls,
        values: Iterable[int],
        ranges: PulseRanges = DEFAULT_PULSE_RANGES,
        deadline: float | None = None,
    ) -> PulseCommand:
        """Build from 7 values in eq. 3 order (5 flexions thumb..pinky, thumb yaw, thumb roll)."""
        items = list(values)
        if len(items) != len(ACTUATOR_NAMES):
            raise PulseCommandError(
                f"a pulse command has {len(ACTUATOR_NAMES)} values ({', '.join(ACTUATOR_NAMES)}), "
                f"got {len(items)}"
            )
        thumb_flex, index_flex, middle_flex, ring_flex, pinky_flex, thumb_yaw, thumb_roll = items
        return cls(
            thumb_flex,
            index_flex,
            middle_flex,
            ring_flex,
            pinky_flex,
            thumb_yaw,
            thumb_roll,
            ranges=ranges,
            deadline=deadline,
        )

    @classmethod
    def home(cls, ranges: PulseRanges = DEFAULT_PULSE_RANGES) -> PulseCommand:
        """The open hand: every actuator at 0 pulses, or at its range minimum if 0 is outside it."""
        return cls.from_sequence((max(low, min(0, high)) for low, high in ranges.limits), ranges)

    def as_tuple(self) -> tuple[int, ...]:
        """The 7 pulse values in eq. 3 order."""
        return tuple(getattr(self, name) for name in ACTUATOR_NAMES)


@dataclass(frozen=True)
class HandState:
    """Measured hand state: positions in pulses (eq. 3 order) and per-actuator flags.

    `stamp` is `time.monotonic()` (s) when the reading completed.
    """

    pulses: tuple[int, ...]
    alarm: tuple[bool, ...]
    moving: tuple[bool, ...]
    stamp: float

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if f.name != "stamp" and len(value) != len(ACTUATOR_NAMES):
                raise ValueError(
                    f"HandState.{f.name} needs {len(ACTUATOR_NAMES)} entries, got {len(value)}"
                )

    @property
    def any_alarm(self) -> bool:
        """True if at least one actuator reports an alarm."""
        return any(self.alarm)

    def pulse(self, name: str) -> int:
        """Measured position of actuator `name` in pulses."""
        return self.pulses[ACTUATOR_NAMES.index(name)]


class HandDriver(MotionDevice):
    """One hand: connect, command pulses, read the measured state, halt.

    `disconnect()` leaves the hand holding its last position: it never homes the fingers
    nor switches the servos off (fingers would open under load). `halt()` (the e-stop) drops
    any command not yet written and refuses commands until `resume()`; it writes nothing.
    """

    @abc.abstractmethod
    def send_pulses(self, cmd: PulseCommand) -> None:
        """Command the 7 actuator targets (pulses); MotionHaltedError while halted,
        TargetExpiredError once `cmd.deadline` has passed."""

    @abc.abstractmethod
    def read_state(self) -> HandState:
        """Read the measured positions and flags of the 7 actuators."""
