"""The root of the server package's errors (storage has its own root below it)."""

from __future__ import annotations


class ServerError(Exception):
    """Base of the errors raised by the console server's own code."""


__all__ = ["ServerError"]
