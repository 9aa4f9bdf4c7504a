"""The MotoROS1 motion link: one TCP connection, synchronous requests, a latched fault."""

from __future__ import annotations

import logging
import socket
import threading
import time

from drivers.arm.motoros_config import LinkCounters, MotorosConfig
from drivers.arm.motoros_protocol import (
    Command,
    FrameReader,
    JointTrajPtFull,
    MotoMotionCtrl,
    MotoMotionReply,
    MsgType,
    ProtocolError,
    encode,
)
from drivers.errors import DriverConnectionError, DriverError

logger = logging.getLogger(__name__)


def open_socket(config: MotorosConfig, port: int, kind: str) -> socket.socket:
    """A TCP connection to the controller's `port` ("motion" or "state" in messages)."""
    try:
        sock = socket.create_connection((config.host, port), config.connect_timeout)
    except OSError as e:
        raise DriverConnectionError(f"{kind} port {config.host}:{port} unreachable: {e}") from e
    sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
    return sock


class MotionLink:
    """Requests and replies on the motion port.

    `lock` serialises every exchange (callers hold it around multi-request sequences). A lost
    link, a missing or garbled reply latches a fault: the socket is closed (which makes MotoROS
    stop motion) and every request raises until `reopen()`.
    """

    def __init__(self, config: MotorosConfig, counters: LinkCounters) -> None:
        self.config, self._counters = config, counters
        self.lock = threading.RLock()
        self._sock: socket.socket | None = None
        self._reader = FrameReader(config.byte_order, strict=True)
        self._ctrl_seq = 0
        self.fault: str | None = None
        """Why the link is faulted, or None."""

    @property
    def is_open(self) -> bool:
        return self._sock is not None and self.fault is None

    def open(self) -> None:
        """Connect (replacing any previous socket) and clear a latched fault."""
        with self.lock:
            self.close()
            self._sock = open_socket(self.config, self.config.motion_port, "motion")
            self.fault = None

    def close(self) -> None:
        with self.lock:
            sock, self._sock = self._sock, None
            self._reader = FrameReader(self.config.byte_order, strict=True)
            if sock is not None:
                sock.close()

    def check(self) -> None:
        """Raise DriverError unless the link is open and not faulted."""
        if self.fault is not None:
            raise DriverError(f"motion link faulted ({self.fault}); call reconnect()")
        if self._sock is None:
            raise DriverError("arm not connected: call connect()")

    def command(self, command: Command) -> MotoMotionReply:
        """Send one MOTO_MOTION_CTRL request and return its reply."""
        with self.lock:
            self._ctrl_seq += 1
            return self.request(MotoMotionCtrl(self.config.group, self._ctrl_seq, command))

    def request(self, msg: MotoMotionCtrl | JointTrajPtFull) -> MotoMotionReply:
        """Send `msg` and wait for its reply (at most `reply_timeout` s)."""
        with self.lock:
            self.check()
            sock = self._sock
            assert sock is not None
            is_ctrl = isinstance(msg, MotoMotionCtrl)
            if isinstance(msg, MotoMotionCtrl):
                name, expected = Command(msg.command).name, int(msg.command)
            else:
                name, expected = "point", int(MsgType.JOINT_TRAJ_PT_FULL)
            deadline = time.monotonic() + self.config.reply_timeout
            try:
                sock.sendall(encode(msg, self.config.byte_order))
                if not is_ctrl:
                    self._counters.add("point_frames_sent")
                return self._await_reply(sock, msg.sequence, expected, deadline)
            except TimeoutError as e:
                raise self._latch(f"no reply to {name} within {self.config.reply_timeout} s") from e
            except ProtocolError as e:
                self._counters.add("protocol_errors")
                raise self._latch(f"garbled reply to {name}: {e}") from e
            except OSError as e:
                raise self._latch(f"link lost during {name}: {e}") from e

    def _await_reply(
        self, sock: socket.socket, sequence: int, expected: int, deadline: float
    ) -> MotoMotionReply:
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise TimeoutError
            sock.settimeout(remaining)
            data = sock.recv(4096)
            if not data:
                raise ConnectionError("peer closed the connection")
            for reply in self._reader.feed(data):
                if not isinstance(reply, MotoMotionReply):
                    logger.debug("ignoring %s on the motion port", type(reply).__name__)
                    continue
                if reply.sequence != sequence or reply.command != expected:
                    raise ProtocolError(
                        f"reply to {reply.command}/{reply.sequence} while waiting for "
                        f"{expected}/{sequence}"
                    )
                return reply

    def _latch(self, reason: str) -> DriverError:
        self.fault = reason
        self.close()
        logger.error("motion link fault: %s", reason)
        return DriverError(f"motion link fault: {reason}; call reconnect()")
