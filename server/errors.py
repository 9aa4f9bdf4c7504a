"""The root of the console's own errors (the server package's services raise its subclasses;
routes turn them into HTTP answers, the panels into notifications)."""

from __future__ import annotations


class ConsoleError(RuntimeError):
    """A console request cannot be done now; the message says why and what to do."""
