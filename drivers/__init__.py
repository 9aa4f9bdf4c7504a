"""Device drivers: one abstract base per device kind, simulated and real drivers, emulators."""

from drivers.errors import DriverConfigError, DriverError
from drivers.registry import build_driver, parse_driver_spec, register, registered_types

__all__ = [
    "DriverConfigError",
    "DriverError",
    "build_driver",
    "parse_driver_spec",
    "register",
    "registered_types",
]
