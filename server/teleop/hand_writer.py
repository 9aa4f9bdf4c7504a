"""Hand commands from the control cycle: each approved pulse command goes to the hand driver
with its input's deadline (the cycle's oldest input stamp plus the watchdog age), which the
driver checks before it transmits. Called by server/teleop/control_cycle.py under its lock."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

from drivers.errors import DriverError, MotionHaltedError, TargetExpiredError
from drivers.hand.hand import HandDriver, PulseCommand


@dataclass
class HandWriterStats:
    """What the writer did with the commands it got."""

    sent: int = 0
    stale: int = 0  # input too old when its turn came, or its deadline passed in the driver
    refused: int = 0  # the driver was halted: the latch engaged meanwhile


@dataclass(frozen=True)
class HandWritten:
    """The driver took the command: when the call began and returned (clock s), and how long
    the write took (perf counter s)."""

    sent_at: float
    written_at: float
    write_s: float


@dataclass(frozen=True)
class HandWriteFailed:
    """The driver refused the command or failed: a fault for the latch."""

    message: str


class HandWriter:
    """Sends pulse commands to `hand`; remembers the last one sent (`last_sent`)."""

    def __init__(self, hand: HandDriver, clock: Callable[[], float], max_input_age: float):
        self.hand, self._clock, self.max_input_age = hand, clock, max_input_age
        self.stats = HandWriterStats()
        self.last_sent: tuple[int, ...] | None = None

    def write(
        self, pulses: tuple[int, ...], cycle_stamp: float
    ) -> HandWritten | HandWriteFailed | None:
        """Send `pulses` unless the input of `cycle_stamp` is already too old (None: dropped,
        counted as stale or refused)."""
        deadline = cycle_stamp + self.max_input_age
        sent_at = self._clock()
        if not sent_at <= deadline:
            self.stats.stale += 1
            return None
        started = time.perf_counter()
        try:
            self.hand.send_pulses(PulseCommand.from_sequence(pulses, deadline=deadline))
        except TargetExpiredError:
            self.stats.stale += 1
            return None
        except MotionHaltedError:
            self.stats.refused += 1  # the latch engaged meanwhile: the next cycle holds
            return None
        except (DriverError, ValueError) as e:
            return HandWriteFailed(str(e))
        write_s = time.perf_counter() - started
        self.last_sent = pulses
        self.stats.sent += 1
        return HandWritten(sent_at, self._clock(), write_s)


__all__ = ["HandWriteFailed", "HandWriter", "HandWriterStats", "HandWritten"]
