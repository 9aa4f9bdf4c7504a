"""The hand's Modbus register map (YAML, validated) and the pulse <-> register value codec."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from drivers.errors import DriverConfigError
from drivers.hand.hand import ACTUATOR_NAMES, PulseRanges

_PARITIES = ("N", "E", "O")
_ACTUATOR_KEYS = (
    "slave_id",
    "target_register",
    "current_register",
    "status_register",
    "words",
    "pulse_range",
    "home",
    "sign",
)


class RegisterMapError(DriverConfigError):
    """A register map file is missing keys, has overlapping registers or bad ranges."""


@dataclass(frozen=True)
class PortSettings:
    """Serial line settings: baud (bit/s), 8N1-style framing, per-transaction timeout (s)."""

    baudrate: int = 115200
    bytesize: int = 8
    parity: str = "N"
    stopbits: int = 1
    timeout_s: float = 0.05
    retries: int = 2

    def byte_time_s(self) -> float:
        """Wire time of one character (start + data + parity + stop bits), s."""
        bits = 1 + self.bytesize + (0 if self.parity == "N" else 1) + self.stopbits
        return bits / self.baudrate


@dataclass(frozen=True)
class StatusBits:
    """Bit numbers (0..15) of the flags in an actuator's status register."""

    in_position: int
    moving: int
    alarm: int
    servo_on: int


@dataclass(frozen=True)
class CoilMap:
    """Per-station coil addresses: servo on (1 = on) and alarm reset (rising edge resets)."""

    servo_on: int
    alarm_reset: int


@dataclass(frozen=True)
class ActuatorRegisters:
    """Where one actuator lives on the bus and how its pulses map to device counts.

    Registers are 0-based holding-register addresses; a position spans `words` registers
    (1: int16, 2: int32 high word first). Device counts = `sign * pulses`.
    """

    name: str
    slave_id: int
    target_register: int
    current_register: int
    status_register: int
    words: int
    pulse_range: tuple[int, int]
    home: int
    sign: int


@dataclass(frozen=True)
class RegisterMap:
    """The whole map: port settings, status bits, coils and the 7 actuators in eq. 3 order."""

    port: PortSettings
    status_bits: StatusBits
    coils: CoilMap
    actuators: tuple[ActuatorRegisters, ...]
    source: str = ""

    def pulse_ranges(self) -> PulseRanges:
        """The accepted pulse range of each actuator, eq. 3 order."""
        return PulseRanges(tuple(a.pulse_range for a in self.actuators))

    def slave_ids(self) -> tuple[int, ...]:
        """Distinct station ids, in first-use order."""
        return tuple(dict.fromkeys(a.slave_id for a in self.actuators))

    def home_pulses(self) -> tuple[int, ...]:
        """Home position of each actuator (pulses), eq. 3 order."""
        return tuple(a.home for a in self.actuators)


def default_register_map_path() -> Path:
    """The packaged D-Hand 5ST map (`assets/hand/dhand5st_modbus.yaml`)."""
    return Path(__file__).resolve().parents[2] / "assets" / "hand" / "dhand5st_modbus.yaml"


def load(path: str | Path | None = None) -> RegisterMap:
    """Load and validate a register map YAML file (default: the packaged D-Hand 5ST map)."""
    file = Path(path) if path is not None else default_register_map_path()
    try:
        raw = yaml.safe_load(file.read_text(encoding="utf-8"))
    except OSError as e:
        raise RegisterMapError(f"cannot read register map {file}: {e}") from e
    except yaml.YAMLError as e:
        raise RegisterMapError(f"register map {file} is not valid YAML: {e}") from e
    return from_mapping(raw, source=str(file))


def from_mapping(raw: Any, source: str = "<mapping>") -> RegisterMap:
    """Validate a parsed map (the YAML document as Python objects)."""
    where = f"register map {source}"
    top = _mapping(raw, where)
    _require(top, ("port", "status_bits", "coils", "actuators"), where)
    port = _port(_mapping(top["port"], f"{where}: port"), where)
    bits = _status_bits(_mapping(top["status_bits"], f"{where}: status_bits"), where)
    coils = _coils(_mapping(top["coils"], f"{where}: coils"), where)
    acts_raw = _mapping(top["actuators"], f"{where}: actuators")
    unknown = sorted(set(acts_raw) - set(ACTUATOR_NAMES))
    if unknown:
        raise RegisterMapError(
            f"{where}: unknown actuators {unknown} (accepted: {', '.join(ACTUATOR_NAMES)})"
        )
    _require(acts_raw, ACTUATOR_NAMES, f"{where}: actuators")
    actuators = tuple(_actuator(name, acts_raw[name], where) for name in ACTUATOR_NAMES)
    _check_overlaps(actuators, where)
    return RegisterMap(port=port, status_bits=bits, coils=coils, actuators=actuators, source=source)


def encode_counts(counts: int, words: int) -> list[int]:
    """Signed device counts -> `words` 16-bit registers (two's complement, high word first)."""
    bits = 16 * words
    if not -(1 << (bits - 1)) <= counts < (1 << (bits - 1)):
        raise ValueError(f"{counts} counts do not fit a signed {bits}-bit register value")
    value = counts & ((1 << bits) - 1)
    return [(value >> (16 * (words - 1 - i))) & 0xFFFF for i in range(words)]


def decode_counts(registers: Sequence[int], words: int) -> int:
    """`words` 16-bit register values (high word first) -> signed device counts."""
    if len(registers) != words:
        raise ValueError(f"need {words} registers, got {len(registers)}")
    value = 0
    for reg in registers:
        value = (value << 16) | (int(reg) & 0xFFFF)
    bits = 16 * words
    return value - (1 << bits) if value & (1 << (bits - 1)) else value


def _mapping(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise RegisterMapError(f"{where} must be a mapping, got {type(value).__name__}")
    return value


def _require(section: Mapping[str, Any], keys: Sequence[str], where: str) -> None:
    missing = [k for k in keys if k not in section]
    if missing:
        raise RegisterMapError(f"{where} is missing keys: {', '.join(missing)}")


def _int(value: object, where: str, low: int, high: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise RegisterMapError(f"{where} must be an integer in {low}..{high}, got {value!r}")
    return value


def _port(raw: Mapping[str, Any], where: str) -> PortSettings:
    defaults = PortSettings()
    unknown = sorted(set(raw) - set(PortSettings.__dataclass_fields__))
    if unknown:
        raise RegisterMapError(f"{where}: unknown port keys {unknown}")
    parity = raw.get("parity", defaults.parity)
    if parity not in _PARITIES:
        raise RegisterMapError(f"{where}: port.parity must be one of {_PARITIES}, got {parity!r}")
    timeout = raw.get("timeout_s", defaults.timeout_s)
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or not 0 < timeout <= 10:
        raise RegisterMapError(f"{where}: port.timeout_s must be in (0, 10] s, got {timeout!r}")
    return PortSettings(
        baudrate=_int(
            raw.get("baudrate", defaults.baudrate), f"{where}: port.baudrate", 300, 4_000_000
        ),
        bytesize=_int(raw.get("bytesize", defaults.bytesize), f"{where}: port.bytesize", 7, 8),
        parity=parity,
        stopbits=_int(raw.get("stopbits", defaults.stopbits), f"{where}: port.stopbits", 1, 2),
        timeout_s=float(timeout),
        retries=_int(raw.get("retries", defaults.retries), f"{where}: port.retries", 0, 10),
    )


def _status_bits(raw: Mapping[str, Any], where: str) -> StatusBits:
    names = tuple(StatusBits.__dataclass_fields__)
    _require(raw, names, f"{where}: status_bits")
    values = {n: _int(raw[n], f"{where}: status_bits.{n}", 0, 15) for n in names}
    if len(set(values.values())) != len(values):
        raise RegisterMapError(f"{where}: status_bits must be distinct, got {values}")
    return StatusBits(**values)


def _coils(raw: Mapping[str, Any], where: str) -> CoilMap:
    names = tuple(CoilMap.__dataclass_fields__)
    _require(raw, names, f"{where}: coils")
    values = {n: _int(raw[n], f"{where}: coils.{n}", 0, 0xFFFF) for n in names}
    if len(set(values.values())) != len(values):
        raise RegisterMapError(f"{where}: coil addresses must be distinct, got {values}")
    return CoilMap(**values)


def _actuator(name: str, raw: Any, where: str) -> ActuatorRegisters:
    here = f"{where}: actuators.{name}"
    section = _mapping(raw, here)
    _require(section, _ACTUATOR_KEYS, here)
    words = _int(section["words"], f"{here}.words", 1, 2)
    regs = {
        key: _int(
            section[key], f"{here}.{key}", 0, 0x10000 - (words if key != "status_register" else 1)
        )
        for key in ("target_register", "current_register", "status_register")
    }
    pr = section["pulse_range"]
    if not isinstance(pr, Sequence) or isinstance(pr, str) or len(pr) != 2:
        raise RegisterMapError(f"{here}.pulse_range must be [min, max], got {pr!r}")
    low = _int(pr[0], f"{here}.pulse_range[0]", -(1 << 31), (1 << 31) - 1)
    high = _int(pr[1], f"{here}.pulse_range[1]", -(1 << 31), (1 << 31) - 1)
    if low >= high:
        raise RegisterMapError(f"{here}.pulse_range must have min < max, got [{low}, {high}]")
    limit = 1 << (16 * words - 1)
    if max(abs(low), abs(high)) >= limit:
        raise RegisterMapError(
            f"{here}.pulse_range [{low}, {high}] does not fit {words} signed 16-bit word(s)"
        )
    home = _int(section["home"], f"{here}.home", low, high)
    sign = section["sign"]
    if sign not in (1, -1) or isinstance(sign, bool):
        raise RegisterMapError(f"{here}.sign must be 1 or -1, got {sign!r}")
    return ActuatorRegisters(
        name=name,
        slave_id=_int(section["slave_id"], f"{here}.slave_id", 1, 247),
        words=words,
        pulse_range=(low, high),
        home=home,
        sign=sign,
        **regs,
    )


def _check_overlaps(actuators: Sequence[ActuatorRegisters], where: str) -> None:
    """Registers of all actuators on one station must be disjoint."""
    spans: dict[int, list[tuple[int, int, str]]] = {}
    for a in actuators:
        for key, width in (
            ("target_register", a.words),
            ("current_register", a.words),
            ("status_register", 1),
        ):
            start = getattr(a, key)
            spans.setdefault(a.slave_id, []).append((start, start + width, f"{a.name}.{key}"))
    for slave, items in spans.items():
        items.sort()
        for (s0, e0, n0), (s1, e1, n1) in zip(items, items[1:], strict=False):
            if s1 < e0:
                raise RegisterMapError(
                    f"{where}: overlapping registers on slave {slave}: {n0} "
                    f"[{s0:#06x}..{e0 - 1:#06x}] and {n1} [{s1:#06x}..{e1 - 1:#06x}]"
                )
