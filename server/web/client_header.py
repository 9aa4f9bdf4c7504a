"""The ASGI middleware that sets each HTTP request's caller from its X-Atconsole-Control and
X-Atconsole-Client headers (server/core/client_identity.py keeps who is acting)."""

from __future__ import annotations

from server.core.client_identity import (
    CLIENT_HEADER,
    CONTROL_HEADER,
    VALID_CREDENTIAL,
    VALID_NAME,
    Caller,
    current_caller,
)
from server.web.asgi import ASGIApp, Receive, Scope, Send


class ClientIdentity:
    """Sets the caller from the X-Atconsole-Control and X-Atconsole-Client headers for each
    HTTP request (a malformed value counts as none)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        name = credential = None
        for key, value in scope.get("headers") or []:
            header = key.decode("latin-1").lower()
            if header == CLIENT_HEADER:
                text = value.decode("latin-1").strip()
                name = text if VALID_NAME.match(text) else None
            elif header == CONTROL_HEADER:
                text = value.decode("latin-1").strip()
                credential = text if VALID_CREDENTIAL.match(text) else None
        token = current_caller.set(Caller(credential, name))
        try:
            await self.app(scope, receive, send)
        finally:
            current_caller.reset(token)
