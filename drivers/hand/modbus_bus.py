"""One Modbus RTU serial bus (pymodbus client on pyserial) with its errors mapped to DriverError."""

from __future__ import annotations

import inspect
import logging
import os
import select
import threading
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

from pymodbus import FramerType
from pymodbus.client import ModbusSerialClient
from pymodbus.exceptions import ConnectionException, ModbusException, ModbusIOException

from drivers.errors import DriverConnectionError, DriverError, TargetExpiredError
from drivers.hand.register_map import PortSettings

if TYPE_CHECKING:
    from pymodbus.pdu import ModbusPDU

logger = logging.getLogger(__name__)

# pymodbus renamed the station keyword from `slave` to `device_id` in 3.10.
_UNIT_KW = (
    "device_id"
    if "device_id" in inspect.signature(ModbusSerialClient.read_holding_registers).parameters
    else "slave"
)

_EXCEPTION_NAMES = {
    1: "illegal function",
    2: "illegal data address",
    3: "illegal data value",
    4: "slave device failure",
    6: "slave device busy",
}


class BusTimeoutError(DriverError, TimeoutError):
    """A station did not answer within the timeout, retries included."""


class BusExpiredError(BusTimeoutError):
    """A station did not answer a request with a deadline, and the deadline left no time for a
    (further) retry: every attempt went out before the deadline, none after it. The station may
    still have applied an attempt whose answer was lost (it reached the station in time)."""


class BusUnpluggedError(DriverConnectionError):
    """The serial port vanished or reported a hang-up (adapter unplugged, cable cut)."""


class BusProtocolError(DriverError):
    """A station answered with a Modbus exception (rejected address or value)."""


class _SendTooLateError(Exception):
    """Raised by `_RtuSerialClient.send` instead of writing a request after its start-by time."""


class _RtuSerialClient(ModbusSerialClient):
    """pymodbus serial client that waits on the descriptor instead of sleeping between polls,
    makes one attempt per request (ModbusBus retries) and refuses to send after `start_by`.

    The stock client polls with >= 1 ms sleeps until the input size is stable twice; returning
    what has arrived as soon as it arrives (pymodbus asks again while a frame is incomplete) cuts
    each transaction to about its wire time.
    """

    def __init__(self, port: str, settings: PortSettings) -> None:
        super().__init__(
            port,
            framer=FramerType.RTU,
            baudrate=settings.baudrate,
            bytesize=settings.bytesize,
            parity=settings.parity,
            stopbits=settings.stopbits,
            timeout=settings.timeout_s,
            retries=0,  # pymodbus would re-send without looking at a deadline: ModbusBus retries
        )
        self._first_byte_timeout = settings.timeout_s
        self.start_by: float | None = None  # time.monotonic() s; None: no limit

    def set_attempt(self, timeout: float, start_by: float | None) -> None:
        """Wait `timeout` s for the answer of the next request; send it only until `start_by`."""
        self._first_byte_timeout = timeout
        # the transaction manager reads its own copy of the parameters
        self.comm_params.timeout_connect = timeout
        self.transaction.comm_params.timeout_connect = timeout
        self.start_by = start_by

    def send(self, request: bytes, addr: tuple[str, int] | None = None) -> int:
        # The last check before the bytes leave: a thread switch between ModbusBus's check and
        # here cannot push a request past its deadline.
        if request and self.start_by is not None and not time.monotonic() <= self.start_by:
            raise _SendTooLateError
        return super().send(request, addr)

    def recv(self, size: int | None) -> bytes:
        sock = self.socket
        fd = getattr(sock, "fd", None)
        if size is not None or sock is None or fd is None:
            return super().recv(size)
        try:
            if not select.select([fd], [], [], self._first_byte_timeout)[0]:
                return b""
            data = bytearray(sock.read(max(sock.in_waiting, 1)))
            # A frame usually arrives whole; if not, pymodbus calls again for the rest.
            while select.select([fd], [], [], 0)[0] and sock.in_waiting:
                data += sock.read(sock.in_waiting)
            return bytes(data)
        except OSError as e:  # serial.SerialException is an OSError
            self.close()  # type: ignore[no-untyped-call]  # pymodbus leaves close() unannotated
            raise ConnectionException(f"{self.comm_params.host}: {e}") from e


class ModbusBus:
    """Serialized access to one RTU line: every call is one request/response transaction."""

    def __init__(self, port: str, settings: PortSettings) -> None:
        self.port = port
        self.settings = settings
        self.retries_used = 0
        self._lock = threading.Lock()
        self._client: _RtuSerialClient | None = None

    @property
    def is_open(self) -> bool:
        """True while the serial port is open."""
        return self._client is not None and self._client.connected

    def open(self) -> None:
        """Open the port (8N1 etc. from the settings); DriverError with the reason if it fails."""
        if self.port.startswith("/dev/") and not os.path.exists(self.port):
            raise BusUnpluggedError(
                f"hand serial port {self.port} does not exist (is the RS-485 adapter plugged in?)"
            )
        s = self.settings
        client = _RtuSerialClient(self.port, s)
        if not client.connect():
            raise DriverError(
                f"cannot open hand serial port {self.port} at {s.baudrate} baud "
                f"{s.bytesize}{s.parity}{s.stopbits} (missing, busy or no permission)"
            )
        self._client = client
        logger.info("opened %s at %d baud", self.port, s.baudrate)

    def close(self) -> None:
        """Close the port; safe to call twice."""
        with self._lock:
            if self._client is not None:
                self._client.close()  # type: ignore[no-untyped-call]  # as in recv() above
                self._client = None

    def read_registers(self, slave: int, address: int, count: int) -> list[int]:
        """Read `count` holding registers (FC 3) from `slave` starting at `address`."""
        response = self._execute(
            "read_holding_registers",
            slave,
            f"read {count} registers at {address:#06x}",
            address,
            count=count,
        )
        registers = list(response.registers)
        if len(registers) != count:  # e.g. a stale reply to an earlier request matched this one
            raise BusProtocolError(
                f"hand slave {slave} answered 'read {count} registers at {address:#06x}' with "
                f"{len(registers)} registers"
            )
        return registers

    def write_registers(
        self, slave: int, address: int, values: Sequence[int], deadline: float | None = None
    ) -> None:
        """Write holding registers (FC 16) of `slave` starting at `address`.

        With a `deadline` (time.monotonic() s) no attempt, first or retry, starts unless its
        request and the answer fit on the wire before the deadline, and each waits for its
        answer at most until the deadline: TargetExpiredError if nothing was sent,
        BusExpiredError if attempts went unanswered and the deadline left no time for another.
        """
        # FC 16 on RTU: station, function, address, count, byte count, values, CRC; the answer
        # echoes station, function, address and count, then its CRC.
        wire_bytes = (9 + 2 * len(values)) + 8
        self._execute(
            "write_registers",
            slave,
            f"write {len(values)} registers at {address:#06x}",
            address,
            list(values),
            deadline=deadline,
            wire_s=wire_bytes * self.settings.byte_time_s(),
        )

    def write_coil(self, slave: int, address: int, value: bool) -> None:
        """Write one coil (FC 5) of `slave`."""
        self._execute(
            "write_coil", slave, f"write coil {address:#06x}={int(value)}", address, value
        )

    def _execute(
        self,
        method: str,
        slave: int,
        what: str,
        *args: object,
        deadline: float | None = None,
        wire_s: float = 0.0,
        **kwargs: object,
    ) -> ModbusPDU:
        """One request in up to `retries + 1` attempts of `timeout_s` each; with a `deadline`,
        an attempt starts only if it can complete (`wire_s`) before it and waits until it."""
        s = self.settings
        attempts = s.retries + 1
        with self._lock:
            client = self._client
            if client is None:
                raise BusUnpluggedError(f"hand serial port {self.port} is not open")
            attempt = 0
            while True:
                timeout, start_by = s.timeout_s, None
                if deadline is not None:
                    start_by = deadline - wire_s
                    left = deadline - time.monotonic()
                    if not left - wire_s >= 0:
                        raise self._expired(slave, what, attempt, deadline)
                    timeout = min(timeout, left)
                client.set_attempt(timeout, start_by)
                try:
                    # every request method of the sync client returns its response PDU
                    response: ModbusPDU = getattr(client, method)(
                        *args, **kwargs, **{_UNIT_KW: slave}
                    )
                    self.retries_used += attempt > 0
                    break
                except _SendTooLateError:
                    raise self._expired(slave, what, attempt, deadline) from None
                except ModbusIOException as e:
                    lost = self._link_lost()
                    if lost:
                        raise BusUnpluggedError(f"hand link lost on {self.port}: {lost}") from e
                    self.retries_used += attempt > 0  # a retry was sent (and went unanswered)
                    attempt += 1
                    if attempt == attempts:
                        raise BusTimeoutError(
                            f"hand slave {slave} did not answer '{what}' within "
                            f"{s.timeout_s:.3f} s x {attempts} attempts on {self.port}"
                        ) from e
                except (ConnectionException, OSError) as e:
                    reason = self._link_lost() or str(e)
                    raise BusUnpluggedError(f"hand link lost on {self.port}: {reason}") from e
                except ModbusException as e:
                    raise DriverError(f"hand slave {slave}: '{what}' failed: {e}") from e
                finally:
                    client.set_attempt(s.timeout_s, None)
        if response.isError():
            code = getattr(response, "exception_code", 0)
            raise BusProtocolError(
                f"hand slave {slave} rejected '{what}': Modbus exception {code} "
                f"({_EXCEPTION_NAMES.get(code, 'unknown')})"
            )
        return response

    def _expired(
        self, slave: int, what: str, attempts_sent: int, deadline: float | None
    ) -> TargetExpiredError | BusExpiredError:
        """The error for a request whose next attempt would not complete before `deadline`."""
        late = time.monotonic() - (deadline or 0.0)
        when = f"{-late * 1e3:.1f} ms before" if late < 0 else f"{late * 1e3:.1f} ms after"
        if attempts_sent == 0:
            return TargetExpiredError(
                f"hand slave {slave}: '{what}' not sent, {when} its deadline (too late to "
                f"complete on {self.port}): dropped"
            )
        return BusExpiredError(
            f"hand slave {slave} did not answer '{what}' in {attempts_sent} attempt(s) of at most "
            f"{self.settings.timeout_s:.3f} s on {self.port}; no retry sent, {when} its deadline"
        )

    def _link_lost(self) -> str | None:
        """Why the link is gone (port vanished, hang-up, port closed), or None if it looks alive."""
        if self.port.startswith("/dev/") and not os.path.exists(self.port):
            return f"{self.port} vanished"
        client = self._client
        sock = getattr(client, "socket", None)
        if sock is None:
            return "serial port closed after an I/O error"
        fd = getattr(sock, "fd", None)
        if fd is None:
            return None
        poller = select.poll()
        try:
            poller.register(fd, select.POLLIN)
            events = poller.poll(0)
        except (OSError, ValueError) as e:
            return f"serial port unusable: {e}"
        if any(ev & (select.POLLHUP | select.POLLERR | select.POLLNVAL) for _, ev in events):
            return "hang-up reported by the serial port"
        return None
