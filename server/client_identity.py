"""Who is asking: the client a request or a panel action comes from, for control ownership.

An HTTP request names its client with the `X-Atconsole-Client` header (any short text; without
it the client is "api"); a console in the browser acts as "console-<viser client id>". The
ASGI middleware and `acting_as` set it for the duration of a request or a panel action, and
services read it with `current_client()`.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

from server.body_limit import ASGIApp, Receive, Scope, Send

CLIENT_HEADER = "x-atconsole-client"
API_CLIENT = "api"
_VALID = re.compile(r"^[A-Za-z0-9._:@-]{1,64}$")
_current: ContextVar[str | None] = ContextVar("atconsole_client", default=None)


def current_client() -> str:
    """The client of the request or panel action being served ("api" if none was named)."""
    return _current.get() or API_CLIENT


def console_client(client_id: int) -> str:
    """The client name of a browser console (viser client id)."""
    return f"console-{client_id}"


@contextmanager
def acting_as(client: str) -> Iterator[None]:
    """Run the block as `client` (a panel action of one browser console)."""
    token = _current.set(client)
    try:
        yield
    finally:
        _current.reset(token)


class ClientIdentity:
    """Sets `current_client()` from the X-Atconsole-Client header for each HTTP request (a
    malformed name counts as none)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        name = None
        for key, value in scope.get("headers") or []:
            if key.decode("latin-1").lower() == CLIENT_HEADER:
                text = value.decode("latin-1").strip()
                name = text if _VALID.match(text) else None
        token = _current.set(name)
        try:
            await self.app(scope, receive, send)
        finally:
            _current.reset(token)
