"""Settings and counters of the Modbus RTU hand driver."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from drivers.errors import DriverConfigError
from drivers.registry import reject_unknown_keys


@dataclass(frozen=True)
class ModbusHandConfig:
    """Settings of a Modbus hand; `timeout_s`, `retries` and `baudrate` override the map's port.

    `max_rate_hz` bounds pulse writes (Hz); that many `max_consecutive_timeouts` latch a fault.
    """

    port: str
    map: str | None = None
    max_rate_hz: float = 50.0
    timeout_s: float | None = None
    retries: int | None = None
    baudrate: int | None = None
    max_consecutive_timeouts: int = 3
    servo_on_connect: bool = True

    @classmethod
    def from_mapping(cls, config: Mapping[str, Any]) -> ModbusHandConfig:
        """Validate a registry config mapping (without its `type` key)."""
        reject_unknown_keys(cls, config, "modbus hand")
        if "port" not in config:
            raise DriverConfigError("modbus hand config needs 'port' (e.g. /dev/ttyUSB0)")
        cfg = cls(**config)
        if not 0 < cfg.max_rate_hz <= 1000:
            raise DriverConfigError(f"max_rate_hz must be in (0, 1000] Hz, got {cfg.max_rate_hz}")
        if cfg.max_consecutive_timeouts < 1:
            raise DriverConfigError("max_consecutive_timeouts must be >= 1")
        return cfg


@dataclass(frozen=True)
class ModbusHandStats:
    """Counters since connect: writes sent, commands superseded before sending, commands dropped
    at their deadline, reads, timeouts."""

    writes: int
    superseded: int
    expired: int
    reads: int
    timeouts: int
    retries: int
