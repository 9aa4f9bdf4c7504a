"""Errors raised by device drivers."""

from __future__ import annotations


class DriverError(ConnectionError):
    """A device driver failed: connection lost, protocol violation, timeout or latched fault.

    The message says what went wrong and, where it applies, what is accepted.
    """


class DriverConfigError(DriverError, ValueError):
    """A driver configuration is invalid (unknown type, missing or out-of-range key)."""
