"""Errors raised by device drivers."""

from __future__ import annotations


class DriverError(ConnectionError):
    """A device driver failed: connection lost, protocol violation, timeout or latched fault.

    The message says what went wrong and, where it applies, what is accepted.
    """


class DriverConfigError(DriverError, ValueError):
    """A driver configuration is invalid (unknown type, missing or out-of-range key)."""


class MotionHaltedError(DriverError):
    """The device is halted (an e-stop): it refuses every motion command until `resume()`."""


class TargetExpiredError(DriverError):
    """A command's deadline passed before it reached the device: it was dropped, not sent."""
