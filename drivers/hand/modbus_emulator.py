"""Modbus RTU slave emulating the D-Hand 5ST actuators on a pty (`atconsole emulate dhand`)."""

from __future__ import annotations

import argparse
import errno
import logging
import os
import random
import select
import struct
import threading
import time
import tty
from collections import deque
from dataclasses import dataclass
from types import TracebackType

from pymodbus.framer import FramerRTU
from pymodbus.pdu import DecodePDU

from drivers.hand.hand import ACTUATOR_NAMES
from drivers.hand.register_map import (
    ActuatorRegisters,
    RegisterMap,
    decode_counts,
    encode_counts,
    load,
)

logger = logging.getLogger(__name__)

# Modbus exception codes
ILLEGAL_FUNCTION = 0x01
ILLEGAL_ADDRESS = 0x02
ILLEGAL_VALUE = 0x03


@dataclass
class _Actuator:
    """Simulated actuator state, device counts."""

    spec: ActuatorRegisters
    position: float
    target: int
    servo_on: bool = False
    alarm: bool = False


@dataclass
class EmulatorStats:
    """Counters of the emulated bus (requests seen, replies sent, frames discarded, ...)."""

    requests: int = 0
    replies: int = 0
    exceptions: int = 0
    discarded_bytes: int = 0
    ignored_silent: int = 0
    dropped_replies: int = 0  # requests applied but left unanswered (drop_next_replies)
    target_writes: int = 0  # FC 6 / FC 16 requests applied (what moves the actuators)


class DHandEmulator:
    """Seven IAI-style actuators behind a Modbus RTU slave on the master end of a pty.

    The driver opens `port` (the pty slave path). Actuators move toward their targets at
    `pulse_rate` counts/s while their servo is on and no alarm is set. With `wire_timing` each
    reply is delayed by the wire time of request + reply at the map's baud rate.
    """

    def __init__(
        self,
        register_map: RegisterMap | None = None,
        *,
        pulse_rate: float = 6000.0,
        wire_timing: bool = False,
        seed: int = 0,
    ) -> None:
        self.map = register_map if register_map is not None else load()
        self.pulse_rate = float(pulse_rate)
        self.wire_timing = wire_timing
        self.silent = False
        self.stats = EmulatorStats()
        self.frames: deque[bytes] = deque(maxlen=64)  # raw request frames received, newest last
        # time.monotonic() when each target write (FC 6 / FC 16) was applied, newest last
        self.target_write_times: deque[float] = deque(maxlen=64)
        self._rng = random.Random(seed)
        self._framer = FramerRTU(DecodePDU(True))
        self._actuators = [
            _Actuator(spec=a, position=float(a.sign * a.home), target=a.sign * a.home)
            for a in self.map.actuators
        ]
        self._garbage_replies = 0
        self._dropped_replies = 0
        self._short_reads = 0
        self._lock = threading.Lock()
        self._master: int | None = None
        self._slave: int | None = None
        self._port = ""
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        gap = max(3.5 * self.map.port.byte_time_s(), 0.002)
        self._frame_gap_s = gap

    # -- lifecycle -------------------------------------------------------------------------
    @property
    def port(self) -> str:
        """Path of the pty slave end the driver opens (e.g. /dev/pts/3)."""
        return self._port

    def start(self) -> DHandEmulator:
        """Create the pty pair and start serving; returns self."""
        if self._thread is not None:
            return self
        self._master, self._slave = os.openpty()
        tty.setraw(self._master)
        tty.setraw(self._slave)
        self._port = os.ttyname(self._slave)
        self._running.set()
        self._thread = threading.Thread(target=self._serve, name="dhand-emulator", daemon=True)
        self._thread.start()
        logger.info("D-Hand 5ST emulator serving Modbus RTU on %s", self._port)
        return self

    def stop(self) -> None:
        """Stop serving and close the pty (the port vanishes)."""
        self._running.clear()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None
        self._close_fds()

    def unplug(self) -> None:
        """Simulate pulling the USB-RS485 adapter: close both pty ends at once."""
        logger.info("emulator: unplugging %s", self._port)
        self._running.clear()
        self._close_fds()
        if self._thread is not None:
            self._thread.join(timeout=1.0)
            self._thread = None

    def __enter__(self) -> DHandEmulator:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    # -- fault injection and inspection -------------------------------------------------------
    def inject_garbage(self, nbytes: int) -> bytes:
        """Write `nbytes` random bytes onto the line now (noise between frames)."""
        noise = bytes(self._rng.randrange(256) for _ in range(nbytes))
        if self._master is not None:
            os.write(self._master, noise)
        return noise

    def garble_next_replies(self, count: int) -> None:
        """Prefix each of the next `count` replies with random bytes (a noisy line)."""
        with self._lock:
            self._garbage_replies = count

    def drop_next_replies(self, count: int) -> None:
        """Apply each of the next `count` requests but send no answer (a reply lost on the line:
        the master times out although the station acted on the request)."""
        with self._lock:
            self._dropped_replies = count

    def answer_next_reads_short(self, count: int) -> None:
        """Answer each of the next `count` register reads with half the registers asked for (a
        well-formed frame that does not answer the request, as a stale reply would)."""
        with self._lock:
            self._short_reads = count

    def raise_alarm(self, name: str) -> None:
        """Set the alarm of actuator `name`: it stops until the driver resets the alarm."""
        with self._lock:
            self._actuators[ACTUATOR_NAMES.index(name)].alarm = True

    def pulses(self) -> tuple[int, ...]:
        """Current simulated positions in pulses, eq. 3 order."""
        with self._lock:
            return tuple(round(a.position) * a.spec.sign for a in self._actuators)

    def targets(self) -> tuple[int, ...]:
        """Current targets in pulses, eq. 3 order."""
        with self._lock:
            return tuple(a.target * a.spec.sign for a in self._actuators)

    def servo_on(self) -> tuple[bool, ...]:
        """Servo state of each actuator."""
        with self._lock:
            return tuple(a.servo_on for a in self._actuators)

    # -- serving loop ---------------------------------------------------------------------------
    def _close_fds(self) -> None:
        for fd in (self._master, self._slave):
            if fd is not None:
                try:
                    os.close(fd)
                except OSError:
                    pass
        self._master = self._slave = None

    def _serve(self) -> None:
        buf = b""
        last_rx = last_step = time.monotonic()
        poller = select.poll()
        master = self._master
        assert master is not None
        poller.register(master, select.POLLIN)
        while self._running.is_set():
            try:
                events = poller.poll(5)  # ms; a request wakes it at once
            except (OSError, ValueError):
                break
            now = time.monotonic()
            self._step(now - last_step)
            last_step = now
            if events:
                try:
                    chunk = os.read(master, 4096)
                except OSError as e:
                    if e.errno in (errno.EIO, errno.EBADF) and self._running.is_set():
                        time.sleep(0.001)
                        continue
                    break
                buf += chunk
                last_rx = now
            while buf:
                pdu_dev, frame, used = self._extract_frame(buf)
                if used == 0:
                    break
                buf = buf[used:]
                if frame:
                    self._handle(pdu_dev, frame)
            if buf and now - last_rx > self._frame_gap_s:
                self.stats.discarded_bytes += len(buf)
                buf = b""

    def _extract_frame(self, buf: bytes) -> tuple[int, bytes, int]:
        """Hunt for one request frame: (device id, pdu bytes, bytes consumed); 0 consumed = wait."""
        for start in range(len(buf)):
            used, dev_id, _, pdu = self._framer.decode(buf[start:])
            if pdu:
                self.stats.discarded_bytes += start
                self.frames.append(bytes(buf[start : start + len(pdu) + 3]))
                return dev_id, pdu, start + used
            if used == 0 and start == 0:
                # The head may be a frame still arriving: wait unless a later offset decodes.
                continue
        return 0, b"", 0

    def _step(self, dt: float) -> None:
        """Move the actuators toward their targets for `dt` seconds."""
        if dt <= 0:
            return
        travel = self.pulse_rate * dt
        with self._lock:
            for a in self._actuators:
                if not a.servo_on or a.alarm:
                    continue
                error = a.target - a.position
                a.position = (
                    float(a.target)
                    if abs(error) <= travel
                    else a.position + travel * (1 if error > 0 else -1)
                )

    # -- request handling -------------------------------------------------------------------------
    def _handle(self, dev_id: int, pdu: bytes) -> None:
        self.stats.requests += 1
        if self.silent:
            self.stats.ignored_silent += 1
            return
        if dev_id not in self.map.slave_ids():
            return  # not our station: stay quiet like a real RS-485 slave
        fc = pdu[0]
        try:
            reply = self._dispatch(dev_id, fc, pdu[1:])
        except _ModbusException as e:
            self.stats.exceptions += 1
            reply = bytes([fc | 0x80, e.code])
        frame = self._framer.encode(reply, dev_id, 0)
        with self._lock:
            dropped = self._dropped_replies > 0
            if dropped:
                self._dropped_replies -= 1
            noisy = self._garbage_replies > 0
            if noisy:
                self._garbage_replies -= 1
        if dropped:
            self.stats.dropped_replies += 1
            return
        if noisy:
            frame = bytes(self._rng.randrange(256) for _ in range(5)) + frame
        if self.wire_timing:
            time.sleep((len(pdu) + 3 + len(frame)) * self.map.port.byte_time_s())
        master = self._master
        if master is None:
            return
        try:
            os.write(master, frame)
            self.stats.replies += 1
        except OSError:
            logger.debug("emulator: reply dropped, pty closed")

    def _dispatch(self, dev_id: int, fc: int, data: bytes) -> bytes:
        if fc in (0x03, 0x04):
            address, count = _unpack(">HH", data)
            with self._lock:
                short, self._short_reads = self._short_reads > 0, max(0, self._short_reads - 1)
            count = count // 2 if short else count
            regs = [self._read_register(dev_id, address + i) for i in range(count)]
            return struct.pack(f">BB{count}H", fc, 2 * count, *regs)
        if fc == 0x06:
            address, value = _unpack(">HH", data)
            self._write_registers(dev_id, address, [value])
            self._count_target_write()
            return bytes([fc]) + data[:4]
        if fc == 0x10:
            address, count, nbytes = _unpack(">HHB", data)
            if nbytes != 2 * count or len(data) < 5 + nbytes:
                raise _ModbusException(ILLEGAL_VALUE)
            values = list(struct.unpack(f">{count}H", data[5 : 5 + nbytes]))
            self._write_registers(dev_id, address, values)
            self._count_target_write()
            return struct.pack(">BHH", fc, address, count)
        if fc == 0x01:
            address, count = _unpack(">HH", data)
            bits = [self._read_coil(dev_id, address + i) for i in range(count)]
            packed = bytes(
                sum(1 << j for j, b in enumerate(bits[i : i + 8]) if b) for i in range(0, count, 8)
            )
            return bytes([fc, len(packed)]) + packed
        if fc == 0x05:
            address, value = _unpack(">HH", data)
            if value not in (0x0000, 0xFF00):
                raise _ModbusException(ILLEGAL_VALUE)
            self._write_coil(dev_id, address, value == 0xFF00)
            return bytes([fc]) + data[:4]
        raise _ModbusException(ILLEGAL_FUNCTION)

    def _count_target_write(self) -> None:
        self.target_write_times.append(time.monotonic())
        self.stats.target_writes += 1

    def _on_station(self, dev_id: int) -> list[_Actuator]:
        return [a for a in self._actuators if a.spec.slave_id == dev_id]

    def _read_register(self, dev_id: int, address: int) -> int:
        bits = self.map.status_bits
        with self._lock:
            for a in self._on_station(dev_id):
                s = a.spec
                for base, value in (
                    (s.target_register, a.target),
                    (s.current_register, round(a.position)),
                ):
                    if base <= address < base + s.words:
                        return encode_counts(value, s.words)[address - base]
                if address == s.status_register:
                    moving = a.servo_on and not a.alarm and round(a.position) != a.target
                    word = (
                        (a.alarm << bits.alarm)
                        | (a.servo_on << bits.servo_on)
                        | (moving << bits.moving)
                        | ((round(a.position) == a.target) << bits.in_position)
                    )
                    return int(word)
                if s.current_register < address < s.status_register:
                    return 0  # reserved words inside the state block
        raise _ModbusException(ILLEGAL_ADDRESS)

    def _write_registers(self, dev_id: int, address: int, values: list[int]) -> None:
        """Write target registers: one actuator's, or several adjacent ones in one request.

        The request must cover whole target blocks exactly; nothing is applied unless every
        covered target is in range (the write is atomic, as a controller latches a full frame).
        """
        end = address + len(values)
        with self._lock:
            covered = sorted(
                (a for a in self._on_station(dev_id) if address <= a.spec.target_register < end),
                key=lambda a: a.spec.target_register,
            )
            cursor, updates = address, []
            for a in covered:
                s = a.spec
                if s.target_register != cursor or s.target_register + s.words > end:
                    raise _ModbusException(ILLEGAL_ADDRESS)
                offset = s.target_register - address
                counts = decode_counts(values[offset : offset + s.words], s.words)
                low, high = sorted((s.sign * s.pulse_range[0], s.sign * s.pulse_range[1]))
                if not low <= counts <= high:
                    raise _ModbusException(ILLEGAL_VALUE)
                updates.append((a, counts))
                cursor += s.words
            if not updates or cursor != end:
                raise _ModbusException(ILLEGAL_ADDRESS)
            for a, counts in updates:
                a.target = counts

    def _read_coil(self, dev_id: int, address: int) -> bool:
        coils = self.map.coils
        with self._lock:
            station = self._on_station(dev_id)
            if address == coils.servo_on:
                return all(a.servo_on for a in station)
            if address == coils.alarm_reset:
                return False
        raise _ModbusException(ILLEGAL_ADDRESS)

    def _write_coil(self, dev_id: int, address: int, on: bool) -> None:
        coils = self.map.coils
        with self._lock:
            station = self._on_station(dev_id)
            if address == coils.servo_on:
                for a in station:
                    a.servo_on = on
                return
            if address == coils.alarm_reset:
                if on:
                    for a in station:
                        a.alarm = False
                return
        raise _ModbusException(ILLEGAL_ADDRESS)


class _ModbusException(Exception):
    def __init__(self, code: int) -> None:
        super().__init__(code)
        self.code = code


def _unpack(fmt: str, data: bytes) -> tuple[int, ...]:
    size = struct.calcsize(fmt)
    if len(data) < size:
        raise _ModbusException(ILLEGAL_VALUE)
    return struct.unpack(fmt, data[:size])


def main(argv: list[str] | None = None) -> int:
    """Run the emulator until Ctrl-C; the pty path to open is logged to stderr."""
    parser = argparse.ArgumentParser(
        prog="atconsole emulate dhand",
        description="Emulate the D-Hand 5ST Modbus RTU bus on a pty.",
    )
    parser.add_argument(
        "--map", default=None, help="register map YAML (default: packaged D-Hand map)"
    )
    parser.add_argument("--pulse-rate", type=float, default=6000.0, help="actuator speed, pulses/s")
    parser.add_argument("--wire-timing", action="store_true", help="delay replies by the wire time")
    parser.add_argument("--seed", type=int, default=0, help="seed of the noise generator")
    args = parser.parse_args(argv)
    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.INFO, format="%(levelname)s %(name)s: %(message)s")
    emulator = DHandEmulator(
        load(args.map), pulse_rate=args.pulse_rate, wire_timing=args.wire_timing, seed=args.seed
    )
    with emulator:
        logger.info("open the hand with port=%s (Ctrl-C to stop)", emulator.port)
        try:
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            logger.info("emulator stopped")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
