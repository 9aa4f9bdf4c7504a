"""The root of the server package's errors (storage has its own root below it)."""

from __future__ import annotations


class ServerError(Exception):
    """Base of the errors raised by the console server's own code."""


class ConsoleError(ServerError, RuntimeError):
    """A console request cannot be done now; the message says why and what to do (routes turn
    it into an HTTP answer, the panels into a notification)."""


__all__ = ["ConsoleError", "ServerError"]
