"""Errors of the demonstrations package (recording, replay, export)."""

from __future__ import annotations

from server.errors import ConsoleError


class DemoError(ConsoleError):
    """A demonstration cannot be recorded, read or exported; the message says why."""


class EpisodeFileError(DemoError):
    """An episode's files are missing or unreadable (beyond a truncated last record)."""
