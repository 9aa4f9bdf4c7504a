"""Settings of a MotoROS1 arm and the counters its links keep."""

from __future__ import annotations

import dataclasses
import threading
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drivers.arm.motoros_protocol import BYTE_ORDERS, ByteOrder
from drivers.errors import DriverConfigError
from drivers.registry import reject_unknown_keys
from sim.arm_limits import SDA5F_JOINT_NAMES, SDA5F_LIMITS, JointLimits


@dataclass(frozen=True)
class MotorosConfig:
    """Settings of one MotoROS1 arm. Times in s, `max_trajectory_time` in s of trajectory time.

    `velocity_scale` (0..1] is the share of each joint's velocity limit used to time a target
    given without `time_from_start`; `min_segment_time` is the shortest such segment.
    """

    host: str
    motion_port: int = 50240
    state_port: int = 50241
    byte_order: ByteOrder = "little"
    group: int = 0
    joint_count: int = 7
    connect_timeout: float = 2.0
    reply_timeout: float = 1.0
    max_feedback_age: float = 0.2
    settle_timeout: float = 1.0
    busy_retry_delay: float = 0.005
    busy_timeout: float = 2.0
    min_segment_time: float = 0.02
    velocity_scale: float = 0.5
    max_trajectory_time: float = 14_000.0
    reconnect_backoff_min: float = 0.05
    reconnect_backoff_max: float = 1.0
    auto_enable: bool = True
    servo_off_on_disconnect: bool = True
    limits: JointLimits = SDA5F_LIMITS

    def __post_init__(self) -> None:
        if not isinstance(self.host, str) or not self.host:
            raise DriverConfigError(f"host {self.host!r} invalid (accepted: a host name or IP)")
        if self.byte_order not in BYTE_ORDERS:
            raise DriverConfigError(
                f"byte_order {self.byte_order!r} invalid (accepted: {BYTE_ORDERS})"
            )
        for name in ("motion_port", "state_port"):
            port = getattr(self, name)
            if not isinstance(port, int) or not 0 < port < 65536:
                raise DriverConfigError(f"{name} {port!r} invalid (accepted: 1..65535)")
        if not isinstance(self.group, int) or not 0 <= self.group <= 3:
            raise DriverConfigError(f"group {self.group!r} invalid (accepted: 0..3)")
        if self.joint_count != self.limits.joint_count or not 1 <= self.joint_count <= 10:
            raise DriverConfigError(
                f"joint_count {self.joint_count} must match the limits "
                f"({self.limits.joint_count} joints) and be 1..10"
            )
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type == "float" and not (isinstance(value, int | float) and value > 0):
                raise DriverConfigError(f"{f.name} {value!r} invalid (accepted: a number > 0)")
        if self.velocity_scale > 1.0:
            raise DriverConfigError(
                f"velocity_scale {self.velocity_scale} invalid (accepted: 0..1]"
            )

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> MotorosConfig:
        """Build from a config mapping; `limits` may be a mapping of lower/upper/velocity lists."""
        reject_unknown_keys(cls, config, "motoros arm config")
        if "host" not in config:
            raise DriverConfigError("motoros arm config needs 'host' (controller address)")
        params = dict(config)
        limits = params.get("limits")
        if isinstance(limits, Mapping):
            try:
                params["limits"] = JointLimits(
                    names=tuple(limits.get("names", SDA5F_JOINT_NAMES)),
                    lower=tuple(limits["lower"]),
                    upper=tuple(limits["upper"]),
                    velocity=tuple(limits["velocity"]),
                )
            except (KeyError, TypeError, ValueError) as e:
                raise DriverConfigError(
                    f"motoros arm limits invalid ({e}); give lower/upper (rad) and velocity "
                    f"(rad/s) lists"
                ) from e
        return cls(**params)


@dataclass(frozen=True)
class MotorosLinkStats:
    """Counters of the two links since the driver was built."""

    feedback_frames: int
    status_frames: int
    garbled_bytes: int
    protocol_errors: int
    bad_feedback: int
    state_reconnects: int
    busy_retries: int
    points_sent: int
    point_frames_sent: int  # every JOINT_TRAJ_PT_FULL put on the wire (resends included)
    points_expired: int  # dropped at their deadline instead of being (re)sent


class LinkCounters:
    """Thread-safe counters named after the fields of MotorosLinkStats."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._counts = dict.fromkeys((f.name for f in dataclasses.fields(MotorosLinkStats)), 0)

    def add(self, name: str, n: int = 1) -> None:
        with self._lock:
            self._counts[name] += n

    def get(self, name: str) -> int:
        with self._lock:
            return self._counts[name]

    def snapshot(self) -> MotorosLinkStats:
        with self._lock:
            return MotorosLinkStats(**self._counts)
