"""ASGI middleware: only the console's own pages (and configured origins) may change state or
open the viewer websocket; requests naming another Host are refused outright (DNS rebinding).

Bulk reads (the episode export, the trials CSV) are checked like state changes: a foreign page
must not be able to start them (they cost the server minutes of work).

Requests with an `Authorization: Bearer` header (scripts) skip the Origin check: a browser
cannot add that header to a cross-origin request without a CORS preflight, which this server
never grants.
"""

from __future__ import annotations

import logging

from server.core.origins import SAFE_METHODS, OriginPolicy
from server.web.asgi import ASGIApp, Receive, Scope, Send, header_map, send_json_error

logger = logging.getLogger(__name__)

BULK_READS = frozenset({"/api/demos/export.zip", "/api/trials.csv"})


class SameOriginGuard:
    """403 for a foreign Host, and for a state-changing request or websocket from a foreign
    origin; each refusal is logged with the method, the path (never the query) and why."""

    def __init__(self, app: ASGIApp, policy: OriginPolicy) -> None:
        self.app, self.policy = app, policy

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        headers = header_map(scope)
        refusal = self.policy.host_refusal(headers.get("host"))
        if refusal is None and _changes_state(scope, headers):
            refusal = self.policy.origin_refusal(scope.get("scheme", "http"), headers)
        if refusal is None:
            await self.app(scope, receive, send)
            return
        method = scope.get("method", "WEBSOCKET")
        logger.warning("refused %s %s: %s", method, scope.get("path", "")[:200], refusal)
        await send_json_error(scope, send, 403, f"forbidden: {refusal}")


def _changes_state(scope: Scope, headers: dict[str, str]) -> bool:
    if headers.get("authorization", "").lower().startswith("bearer "):
        return False
    if scope.get("path") in BULK_READS:
        return True
    return scope["type"] == "websocket" or scope.get("method", "GET") not in SAFE_METHODS


__all__ = ["SameOriginGuard"]
