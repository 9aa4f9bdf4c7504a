"""Closes viser's own port to everyone but the console's relay (server/web/viewer_relay.py).

viser runs its own websocket (and static file) server on a loopback port, with no
authentication and no Origin check: any local process, or a page scanning ports, could speak to
it directly and act as a console. The gate gives that server a per-process secret, made at
start and never shown: every request to viser's port (websocket handshake or plain HTTP) must
carry it in the `X-Atconsole-Relay` header, which only the relay sends (after the console's
own token and Origin checks); anything else gets `403` before viser sees it. The check sits in
the `process_request` hook of the `websockets` server viser runs (websockets.asyncio.server
`Server.process_request`, consulted for each opening handshake), wrapped around viser's own
hook (which serves its client files). Connections that came in before the gate closed are
dropped.

A browser console's liveness is therefore the relay's: uvicorn pings the browser side (every
0.5 s, closed after 1 s without an answer, server/cli/serve.py) and the relay closes its
viser connection when the browser's ends.
"""

from __future__ import annotations

import gc
import hmac
import http
import logging
import secrets
from collections.abc import Callable
from typing import Any

import viser
import websockets.asyncio.server as ws_server
from websockets.http11 import Request, Response

from server.errors import ServerError

logger = logging.getLogger(__name__)

RELAY_HEADER = "X-Atconsole-Relay"


class ViewerGateError(ServerError):
    """viser's websocket server could not be found or gated (the console does not start)."""


ProcessRequest = Callable[[ws_server.ServerConnection, Request], Any]


class ViewerGate:
    """The secret of one viser server; `close(server)` gates its port, `headers()` are what
    the relay presents."""

    def __init__(self) -> None:
        self._secret = secrets.token_urlsafe(32)

    def headers(self) -> dict[str, str]:
        return {RELAY_HEADER: self._secret}

    def admits(self, presented: str | None) -> bool:
        return presented is not None and hmac.compare_digest(
            presented.encode("utf-8", "replace"), self._secret.encode()
        )

    def close(self, server: viser.ViserServer) -> None:
        """Gate `server`'s port: from now on only requests with the secret pass."""
        port = server.get_port()
        websock = _websockets_server(port)
        inner: ProcessRequest | None = websock.process_request

        def process_request(
            connection: ws_server.ServerConnection, request: Request
        ) -> Response | Any:
            if not self.admits(request.headers.get(RELAY_HEADER)):
                logger.warning(
                    "viser port: refused a request without the relay's secret (%s)",
                    request.headers.get("Origin") or "no Origin",
                )
                return connection.respond(
                    http.HTTPStatus.FORBIDDEN, "open the console's own address, not this port\n"
                )
            return inner(connection, request) if inner is not None else None

        websock.process_request = process_request
        # Anyone who connected before the gate closed is dropped (their browser, if it was one
        # of ours through the relay, reconnects through it with the secret).
        server._websock_server.disconnect_all_clients()
        logger.debug("viser port %d gated", port)


def _websockets_server(port: int) -> ws_server.Server:
    """The websockets Server listening on `port` in this process (viser keeps it to itself)."""
    for candidate in gc.get_objects():
        if not isinstance(candidate, ws_server.Server):
            continue
        sockets = getattr(candidate.server, "sockets", None) or ()
        if any(sock.getsockname()[1] == port for sock in sockets):
            return candidate
    raise ViewerGateError(
        f"viser's websocket server on port {port} was not found: this viser/websockets version "
        "keeps it elsewhere, and the console does not start with its port open"
    )
