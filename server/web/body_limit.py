"""ASGI middleware that caps request bodies while they stream in (uvicorn has no such limit)."""

from __future__ import annotations

from server.web.asgi import ASGIApp, Message, Receive, Scope, Send, send_json_error


class BodySizeLimit:
    """Refuse HTTP requests whose body exceeds `max_bytes` with 413, counting bytes as they arrive
    (a lying or missing Content-Length does not get past it); nothing of the body is kept."""

    def __init__(self, app: ASGIApp, max_bytes: int) -> None:
        self.app, self.max_bytes = app, max_bytes

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        headers = dict(scope.get("headers") or [])
        declared = headers.get(b"content-length")
        if declared is not None and declared.isdigit() and int(declared) > self.max_bytes:
            await self._refuse(scope, send)
            return
        received = 0
        refused = False

        async def counting_receive() -> Message:
            nonlocal received, refused
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > self.max_bytes:
                    # Answer now; the app sees the client gone and its own reply is dropped.
                    refused = True
                    await self._refuse(scope, send)
                    return {"type": "http.disconnect"}
            return message

        async def guarded_send(message: Message) -> None:
            if not refused:
                await send(message)

        try:
            await self.app(scope, counting_receive, guarded_send)
        except Exception:
            if not refused:
                raise

    async def _refuse(self, scope: Scope, send: Send) -> None:
        limit_mb = self.max_bytes / (1024 * 1024)
        detail = f"request body larger than the {limit_mb:.0f} MB limit; upload a smaller mesh"
        await send_json_error(scope, send, 413, detail)
