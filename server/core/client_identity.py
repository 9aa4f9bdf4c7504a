"""Who is asking: the control credential and display name of a request or a panel action.

Control is a credential, not a name. `POST /api/control` hands the new holder an unguessable
credential, which every holder action presents in the `X-Atconsole-Control` header; each
browser console gets its own per-connection secret (server/console/teleop.py), which its panel
actions and its safety bar present. Nothing else identifies a caller for control: a request
without a credential can press the e-stop, stop and read, and nothing more. The
`X-Atconsole-Client` header (any short text) only names the caller for display (who holds
control, who pressed the e-stop, who recorded an episode). The ASGI middleware
(server/web/client_header.py) and `acting_as` set both for the duration of a request or a panel
action; services read them with `current_credential()` and `current_name()`.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass

CONTROL_HEADER = "x-atconsole-control"
CLIENT_HEADER = "x-atconsole-client"
UNNAMED = "an unnamed API client"
VALID_NAME = re.compile(r"^[A-Za-z0-9._:@-]{1,64}$")
VALID_CREDENTIAL = re.compile(r"^[A-Za-z0-9_-]{16,128}$")


@dataclass(frozen=True)
class Caller:
    """A request's or panel action's control `credential` (None: none presented) and display
    `name` (None: unnamed)."""

    credential: str | None = None
    name: str | None = None

    def __repr__(self) -> str:  # never print a credential
        return f"Caller(name={self.name!r}, credential={'set' if self.credential else None})"


_NOBODY = Caller()
current_caller: ContextVar[Caller | None] = ContextVar("atconsole_caller", default=None)


def current_credential() -> str | None:
    """The control credential the request or panel action presents (None: none)."""
    return (current_caller.get() or _NOBODY).credential


def current_name() -> str:
    """Who is asking, for display (UNNAMED if the caller gave no name)."""
    return (current_caller.get() or _NOBODY).name or UNNAMED


def console_name(client_id: int) -> str:
    """The display name of a browser console (viser client id: restarts at 0 with the server)."""
    return f"console-{client_id}"


@contextmanager
def acting_as(credential: str | None, name: str | None = None) -> Iterator[None]:
    """Run the block as the caller with `credential` (a panel action of one browser console)."""
    token = current_caller.set(Caller(credential, name))
    try:
        yield
    finally:
        current_caller.reset(token)
