"""Errors raised by device drivers."""

from __future__ import annotations


class DriverError(Exception):
    """The root of the drivers' errors: a device failed (connection lost, protocol violation,
    timeout, latched fault) or its configuration or file is invalid.

    The message says what went wrong and, where it applies, what is accepted. A configuration
    or file error is not a ConnectionError: only the connection errors below are.
    """


class DriverConnectionError(DriverError, ConnectionError):
    """The link to the device could not be opened or was lost."""


class DriverConfigError(DriverError, ValueError):
    """A driver configuration is invalid (unknown type, missing or out-of-range key)."""


class MotionHaltedError(DriverError):
    """The device is halted (an e-stop): it refuses every motion command until `resume()`."""


class TargetExpiredError(DriverError):
    """A command's deadline passed before it reached the device: it was dropped, not sent."""
