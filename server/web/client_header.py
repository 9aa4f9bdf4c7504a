"""The ASGI middleware that names each HTTP request's client from its X-Atconsole-Client
header (server/core/client_identity.py keeps who is acting)."""

from __future__ import annotations

from server.core.client_identity import CLIENT_HEADER, VALID_NAME, current
from server.web.asgi import ASGIApp, Receive, Scope, Send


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
                name = text if VALID_NAME.match(text) else None
        token = current.set(name)
        try:
            await self.app(scope, receive, send)
        finally:
            current.reset(token)
