"""Hand drivers: the abstract base, the Modbus RTU D-Hand 5ST driver and its emulator."""

from drivers.hand.hand import (
    ACTUATOR_NAMES,
    DEFAULT_PULSE_RANGES,
    HandDriver,
    HandState,
    PulseCommand,
    PulseCommandError,
    PulseRanges,
)
from drivers.hand.modbus_bus import BusProtocolError, BusTimeoutError, BusUnpluggedError
from drivers.hand.modbus_hand import HandFaultError, ModbusHand, ModbusHandConfig
from drivers.hand.register_map import RegisterMap, RegisterMapError, default_register_map_path

# The simulated hand registers itself here too (drivers.hand.sim_hand).

__all__ = [
    "ACTUATOR_NAMES",
    "DEFAULT_PULSE_RANGES",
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
