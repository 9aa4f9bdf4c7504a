"""D-Hand 5ST over Modbus RTU: rate-limited pulse writes, state reads, latched fault on unplug."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable, Mapping
from dataclasses import replace
from functools import partial
from typing import Any, TypeVar

from drivers.device import check_deadline
from drivers.errors import DriverError, TargetExpiredError
from drivers.hand.hand import HandDriver, HandState, PulseCommand, PulseRanges
from drivers.hand.modbus_bus import (
    BusExpiredError,
    BusTimeoutError,
    BusUnpluggedError,
    ModbusBus,
)
from drivers.hand.modbus_hand_config import ModbusHandConfig, ModbusHandStats
from drivers.hand.register_map import (
    ActuatorRegisters,
    RegisterMap,
    decode_counts,
    encode_counts,
    load,
)
from drivers.registry import register

logger = logging.getLogger(__name__)

_T = TypeVar("_T")


class HandFaultError(DriverError):
    """The hand driver is latched faulted (link lost or repeated timeouts) until `reset_fault()`."""


class ModbusHand(HandDriver):
    """The hand on a Modbus RTU line, one station per actuator as described by the register map.

    `send_pulses` never blocks on the bus: the newest command replaces any unsent one and a
    writer thread sends it at most `max_rate_hz` times per second, unless its deadline has
    passed by then (dropped and counted in `stats.expired`).

    The deadline holds at delivery, retries included: the driver, not pymodbus, retries an
    unanswered write (`retries` times, `timeout_s` each), and an attempt starts only if its
    request and the answer fit on the wire before the deadline; its wait for the answer ends at
    the deadline (a later answer counts as none). So no request of a command leaves after its
    deadline. An attempt whose answer did not come may still have been applied by the hand, but
    it reached the hand before the deadline; a retry is a new send, checked again. A command
    dropped before any attempt is only counted (`stats.expired`); one whose attempts went
    unanswered until the deadline is counted in `stats.expired` and `stats.timeouts`, and its
    BusExpiredError (a BusTimeoutError) is raised by the next call, like a timeout. A hand with
    several register blocks gets one write per block, each checked: a deadline may pass between
    them (the blocks written stay written, the command counts as expired).

    Losing the port latches a fault; every call then raises HandFaultError until
    `reset_fault()` reopens the link. `halt()` drops the unsent command, waits for a write in
    flight and refuses commands until `resume()`.
    """

    def __init__(self, config: ModbusHandConfig, register_map: RegisterMap | None = None) -> None:
        self.config = config
        self.map = register_map if register_map is not None else load(config.map)
        settings = self.map.port
        if config.timeout_s is not None:
            settings = replace(settings, timeout_s=config.timeout_s)
        if config.retries is not None:
            settings = replace(settings, retries=config.retries)
        if config.baudrate is not None:
            settings = replace(settings, baudrate=config.baudrate)
        self._settings = settings
        self._bus = ModbusBus(config.port, self._settings)
        self._ranges = self.map.pulse_ranges()
        self._cond = threading.Condition()
        self._pending: PulseCommand | None = None
        self._in_flight = False
        self._deferred: DriverError | None = None
        self._fault: DriverError | None = None
        self._stop = False
        self._writer: threading.Thread | None = None
        self._next_write = 0.0
        self._counts = {"writes": 0, "superseded": 0, "expired": 0, "reads": 0, "timeouts": 0}
        self._consecutive_timeouts = 0

    # -- lifecycle -------------------------------------------------------------------------
    @property
    def is_connected(self) -> bool:
        return self._writer is not None

    @property
    def faulted(self) -> bool:
        """True while a fault is latched."""
        return self._fault is not None

    @property
    def pulse_ranges(self) -> PulseRanges:
        """Accepted pulse ranges of this hand (from the register map)."""
        return self._ranges

    def connect(self) -> None:
        if self._writer is not None:
            return
        self._open_link()
        self._stop = False
        self._writer = threading.Thread(
            target=self._write_loop, name="modbus-hand-writer", daemon=True
        )
        self._writer.start()
        logger.info(
            "hand connected on %s (%d stations)", self.config.port, len(self.map.slave_ids())
        )

    def disconnect(self) -> None:
        """Stop writing (an unsent command is dropped) and close the port; servos stay on."""
        with self._cond:
            self._stop = True
            self._pending = None
            self._cond.notify_all()
        if self._writer is not None:
            self._writer.join(timeout=2.0)
            self._writer = None
        self._bus.close()
        self._fault = None
        self._deferred = None
        logger.info("hand disconnected from %s", self.config.port)

    def reset_fault(self) -> None:
        """Clear a latched fault by reopening the port and probing every station."""
        if self._fault is None:
            return
        with self._cond:
            self._pending = None
        self._bus.close()
        self._open_link()
        with self._cond:
            self._fault = None
            self._deferred = None
            self._consecutive_timeouts = 0
            self._cond.notify_all()
        logger.info("hand fault cleared on %s", self.config.port)

    def _open_link(self) -> None:
        self._bus.open()
        try:
            for slave in self.map.slave_ids():
                first = next(a for a in self.map.actuators if a.slave_id == slave)
                self._bus.read_registers(slave, first.status_register, 1)
                if self.config.servo_on_connect:
                    self._bus.write_coil(slave, self.map.coils.servo_on, True)
        except DriverError as e:
            self._bus.close()
            raise DriverError(f"hand on {self.config.port} is not answering: {e}") from e

    # -- commands --------------------------------------------------------------------------
    def send_pulses(self, cmd: PulseCommand) -> None:
        """Queue `cmd` as the newest target (an unsent one is dropped); raises deferred errors."""
        self._check_usable()
        self._ranges.check(cmd.as_tuple())
        with self._cond:
            self._refuse_if_halted("pulse command")
            check_deadline(cmd.deadline, "pulse command")
            if self._pending is not None:
                self._counts["superseded"] += 1
            self._pending = cmd
            self._cond.notify_all()
        self._raise_deferred()

    def _halt_motion(self) -> None:
        """Drop the unsent command and wait (bounded) for a write in flight to finish."""
        s = self._settings
        deadline = time.monotonic() + s.timeout_s * (s.retries + 1) * 3 + 0.05
        with self._cond:
            self._pending = None
            while self._in_flight and time.monotonic() < deadline:
                self._cond.wait(max(0.0, deadline - time.monotonic()))

    def flush(self, timeout: float = 1.0) -> None:
        """Block until the newest command has been written and acknowledged (or raise)."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while (self._pending is not None or self._in_flight) and self._fault is None:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise BusTimeoutError(f"hand command not acknowledged within {timeout:.3f} s")
                self._cond.wait(left)
        self._check_usable()
        self._raise_deferred()

    def read_state(self) -> HandState:
        self._check_usable()
        values: dict[str, tuple[int, int]] = {}
        for slave in self.map.slave_ids():
            acts = [a for a in self.map.actuators if a.slave_id == slave]
            start = min(min(a.current_register, a.status_register) for a in acts)
            end = max(max(a.current_register + a.words, a.status_register + 1) for a in acts)
            regs = self._guarded(partial(self._bus.read_registers, slave, start, end - start))
            for a in acts:
                cur = regs[a.current_register - start : a.current_register - start + a.words]
                values[a.name] = (
                    a.sign * decode_counts(cur, a.words),
                    regs[a.status_register - start],
                )
        self._counts["reads"] += 1
        bits = self.map.status_bits
        words = [values[a.name][1] for a in self.map.actuators]
        return HandState(
            pulses=tuple(values[a.name][0] for a in self.map.actuators),
            alarm=tuple(bool(w >> bits.alarm & 1) for w in words),
            moving=tuple(bool(w >> bits.moving & 1) for w in words),
            stamp=time.monotonic(),
        )

    def reset_alarms(self) -> None:
        """Pulse the alarm-reset coil of every station (rising edge, then back to 0)."""
        self._check_usable()
        for slave in self.map.slave_ids():
            coil = self.map.coils.alarm_reset
            self._guarded(partial(self._bus.write_coil, slave, coil, True))
            self._guarded(partial(self._bus.write_coil, slave, coil, False))

    @property
    def stats(self) -> ModbusHandStats:
        """A snapshot of the counters."""
        return ModbusHandStats(**self._counts, retries=self._bus.retries_used)

    # -- internals ---------------------------------------------------------------------------
    def _check_usable(self) -> None:
        if self._fault is not None:
            raise HandFaultError(
                f"hand is faulted ({self._fault}); call reset_fault() or reconnect"
            )
        if self._writer is None:
            raise DriverError("hand is not connected: call connect() first")

    def _raise_deferred(self) -> None:
        with self._cond:
            err, self._deferred = self._deferred, None
        if err is not None:
            raise err

    def _guarded(self, call: Callable[[], _T]) -> _T:
        """Run one bus call; latch a fault on unplug or on too many timeouts in a row."""
        try:
            result = call()
        except BusUnpluggedError as e:
            self._latch(e)
            raise
        except BusTimeoutError as e:
            self._counts["timeouts"] += 1
            self._consecutive_timeouts += 1
            if self._consecutive_timeouts >= self.config.max_consecutive_timeouts:
                self._latch(e)
            raise
        self._consecutive_timeouts = 0
        return result

    def _latch(self, error: DriverError) -> None:
        if self._fault is None:
            logger.warning("hand fault latched: %s", error)
        self._fault = error

    def _write_loop(self) -> None:
        period = 1.0 / self.config.max_rate_hz
        while True:
            with self._cond:
                while not self._stop and (self._pending is None or self._fault is not None):
                    self._cond.wait()
                if self._stop:
                    return
                wait = self._next_write - time.monotonic()
                if wait > 0:
                    self._cond.wait(wait)
                    continue  # a newer command may have arrived meanwhile: latest wins
                cmd, self._pending = self._pending, None
                if cmd is None or self.halted:  # never None: the wait above ends with one pending
                    continue
                if cmd.deadline is not None and not time.monotonic() <= cmd.deadline:
                    self._counts["expired"] += 1
                    logger.debug("hand command dropped at its deadline")
                    continue
                self._in_flight = True
            started = time.monotonic()
            try:
                self._write_targets(cmd)
                self._counts["writes"] += 1
            except TargetExpiredError:
                self._counts["expired"] += 1
                logger.debug("hand command dropped at its deadline, before it was sent")
            except BusExpiredError as e:
                self._counts["expired"] += 1
                logger.debug("hand command unanswered until its deadline, no retry sent")
                with self._cond:
                    self._deferred = e
            except DriverError as e:
                with self._cond:
                    self._deferred = e
            finally:
                with self._cond:
                    self._in_flight = False
                    self._next_write = started + period
                    self._cond.notify_all()

    def _write_targets(self, cmd: PulseCommand) -> None:
        pulses = dict(zip((a.name for a in self.map.actuators), cmd.as_tuple(), strict=True))
        for slave in self.map.slave_ids():
            acts = sorted(
                (a for a in self.map.actuators if a.slave_id == slave),
                key=lambda a: a.target_register,
            )
            for block in _contiguous(acts):
                regs = [r for a in block for r in encode_counts(a.sign * pulses[a.name], a.words)]
                self._guarded(
                    partial(
                        self._bus.write_registers,
                        slave,
                        block[0].target_register,
                        regs,
                        deadline=cmd.deadline,
                    )
                )


def _contiguous(acts: list[ActuatorRegisters]) -> list[list[ActuatorRegisters]]:
    """Split actuators (sorted by target register) into runs of adjacent target registers."""
    blocks: list[list[ActuatorRegisters]] = []
    for a in acts:
        if blocks and blocks[-1][-1].target_register + blocks[-1][-1].words == a.target_register:
            blocks[-1].append(a)
        else:
            blocks.append([a])
    return blocks


@register("hand", "modbus")
def _build_modbus_hand(config: Mapping[str, Any]) -> ModbusHand:
    return ModbusHand(ModbusHandConfig.from_mapping(config))
