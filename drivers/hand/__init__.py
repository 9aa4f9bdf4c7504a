"""Hand drivers: the abstract base, a simulated hand, the Modbus D-Hand 5ST driver, its emulator.

Only the PyBullet-free names are re-exported: the simulated hand (`drivers.hand.sim_hand`) and
the emulator (`drivers.hand.modbus_emulator`) load PyBullet and are imported from their modules."""

from drivers.hand.hand import (
    ACTUATOR_NAMES,
    DEFAULT_PULSE_RANGES,
    HandDriver,
    HandState,
    PulseCommand,
    PulseCommandError,
    PulseRanges,
)
from drivers.hand.modbus_bus import (
    BusExpiredError,
    BusProtocolError,
    BusTimeoutError,
    BusUnpluggedError,
)
from drivers.hand.modbus_hand import HandFaultError, ModbusHand
from drivers.hand.modbus_hand_config import ModbusHandConfig
from drivers.hand.register_map import RegisterMap, RegisterMapError, default_register_map_path

__all__ = [
    "ACTUATOR_NAMES",
    "DEFAULT_PULSE_RANGES",
    "BusExpiredError",
    "BusProtocolError",
    "BusTimeoutError",
    "BusUnpluggedError",
    "HandDriver",
    "HandFaultError",
    "HandState",
    "ModbusHand",
    "ModbusHandConfig",
    "PulseCommand",
    "PulseCommandError",
    "PulseRanges",
    "RegisterMap",
    "RegisterMapError",
    "default_register_map_path",
]
