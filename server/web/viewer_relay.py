"""Serves the viser client from the app's own origin and relays its websocket to the internal
viser server, so one URL (and one auth boundary) serves the console.

The viser client opens its websocket at the page's URL (http -> ws, trailing slash dropped): the
page at /viewer/ talks to ws://<host>/viewer, which this module relays to viser on 127.0.0.1.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable
from pathlib import Path

import viser
import websockets
from fastapi import APIRouter, WebSocket, WebSocketDisconnect
from fastapi.responses import HTMLResponse, RedirectResponse

logger = logging.getLogger(__name__)

VIEWER_PATH = "/viewer"
_CLIENT_INDEX = Path(viser.__file__).resolve().parent / "client" / "build" / "index.html"


def viewer_router(
    upstream_port: Callable[[], int],
    head_extra: str = "",
    upstream_headers: Callable[[], dict[str, str]] = dict,
) -> APIRouter:
    """Routes: GET /viewer/ (the viser client, with `head_extra` HTML at the end of its head)
    and the websocket /viewer relayed to viser (`upstream_port()` gives the internal viser
    server's port, `upstream_headers()` what the relay presents to it: the gate's secret,
    server/console/viewer_gate.py)."""
    router = APIRouter(tags=["viewer"])
    index_html = _CLIENT_INDEX.read_bytes()
    end = index_html.rfind(b"</head>")
    if head_extra and end >= 0:
        index_html = index_html[:end] + head_extra.encode() + index_html[end:]

    @router.get(VIEWER_PATH, include_in_schema=False)
    async def viewer_redirect() -> RedirectResponse:
        return RedirectResponse(f"{VIEWER_PATH}/")

    @router.get(f"{VIEWER_PATH}/", response_class=HTMLResponse, include_in_schema=False)
    async def viewer_page() -> HTMLResponse:
        return HTMLResponse(index_html)

    @router.websocket(VIEWER_PATH)
    async def viewer_socket(client: WebSocket) -> None:
        requested = [
            p.strip()
            for p in client.headers.get("sec-websocket-protocol", "").split(",")
            if p.strip()
        ]
        subprotocol = next((p for p in requested if p.startswith("viser-v")), None)
        try:
            upstream = await websockets.connect(
                f"ws://127.0.0.1:{upstream_port()}",
                subprotocols=[subprotocol] if subprotocol else None,
                additional_headers=upstream_headers(),
                max_size=None,
                compression=None,
                open_timeout=5,
            )
        except (OSError, websockets.InvalidHandshake) as e:
            logger.warning("viewer relay: viser server unreachable: %s", e)
            await client.close(code=1011)
            return
        await client.accept(subprotocol=subprotocol)
        await _pump(client, upstream)

    return router


async def _pump(client: WebSocket, upstream: websockets.ClientConnection) -> None:
    async def client_to_upstream() -> None:
        while True:
            message = await client.receive()
            if message["type"] == "websocket.disconnect":
                return
            data = message.get("bytes")
            await upstream.send(data if data is not None else message.get("text", ""))

    async def upstream_to_client() -> None:
        async for data in upstream:
            if isinstance(data, bytes):
                await client.send_bytes(data)
            else:
                await client.send_text(data)

    tasks = [asyncio.create_task(client_to_upstream()), asyncio.create_task(upstream_to_client())]
    try:
        await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in tasks:
            task.cancel()
        with contextlib.suppress(Exception, WebSocketDisconnect):
            await upstream.close()
        with contextlib.suppress(Exception):
            await client.close()
