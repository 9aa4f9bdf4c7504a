"""Hand drivers: the abstract base, a simulated hand, the Modbus D-Hand 5ST driver, its emulator."""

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
from drivers.hand.sim_hand import (  # registers the "sim" hand type
    SIM_PULSE_RANGES,
    SimHand,
    SimHandConfig,
    joint_angles_from_pulses,
    pulses_from_joint_angles,
)

__all__ = [
    "ACTUATOR_NAMES",
    "DEFAULT_PULSE_RANGES",
    "SIM_PULSE_RANGES",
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
    "SimHand",
    "SimHandConfig",
    "default_register_map_path",
    "joint_angles_from_pulses",
    "pulses_from_joint_angles",
]
