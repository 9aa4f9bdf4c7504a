"""Who is asking: the client a request or a panel action comes from, for control ownership.

An HTTP request names its client with the `X-Atconsole-Client` header (any short text; without
it the client is "api"); a console in the browser acts as "console-<viser client id>". The
ASGI middleware (server/web/client_header.py) and `acting_as` set it for the duration of a
request or a panel action, and services read it with `current_client()`.
"""

from __future__ import annotations

import re
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar

CLIENT_HEADER = "x-atconsole-client"
API_CLIENT = "api"
VALID_NAME = re.compile(r"^[A-Za-z0-9._:@-]{1,64}$")
current: ContextVar[str | None] = ContextVar("atconsole_client", default=None)


def current_client() -> str:
    """The client of the request or panel action being served ("api" if none was named)."""
    return current.get() or API_CLIENT


def console_client(client_id: int) -> str:
    """The client name of a browser console (viser client id)."""
    return f"console-{client_id}"


@contextmanager
def acting_as(client: str) -> Iterator[None]:
    """Run the block as `client` (a panel action of one browser console)."""
    token = current.set(client)
    try:
        yield
    finally:
        current.reset(token)
