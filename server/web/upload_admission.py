"""ASGI middleware that admits an upload's body only while the uploads being received together
stay within a byte budget, before any of it is read.

The body cap (server/web/body_limit.py) bounds one request; starlette spools a multipart body
to a temporary file before the route (and the parse pool's queue) sees it, so many concurrent
uploads each under the cap could still fill the disk and memory. An upload is counted at its
declared Content-Length, or at the per-request cap when it declares none, from the moment it
is admitted until its response is sent; one that does not fit is answered 503 with Retry-After
at once and nothing of its body is read.
"""

from __future__ import annotations

from collections.abc import Collection

from server.web.asgi import ASGIApp, Receive, Scope, Send, send_json_error

RETRY_AFTER_S = 2
MIB = 1024 * 1024


class UploadAdmission:
    def __init__(
        self,
        app: ASGIApp,
        paths: Collection[str],
        budget_bytes: int,
        request_max_bytes: int,
    ) -> None:
        """`paths`: the upload routes (POST); `budget_bytes`: the bodies received at once across
        them; `request_max_bytes`: what an upload without Content-Length is counted as."""
        self.app, self.paths = app, frozenset(paths)
        self.budget_bytes, self.request_max_bytes = budget_bytes, request_max_bytes
        self.in_flight_bytes = 0
        self.in_flight = 0

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if (
            scope["type"] != "http"
            or scope.get("method") != "POST"
            or scope.get("path", "").rstrip("/") not in self.paths
        ):
            await self.app(scope, receive, send)
            return
        size = self._counted_size(scope)
        # One event loop runs every middleware call: the check and the reservation cannot
        # interleave with another request's.
        if self.in_flight_bytes + size > self.budget_bytes:
            await send_json_error(
                scope,
                send,
                503,
                f"{self.in_flight} uploads ({self.in_flight_bytes / MIB:.1f} MiB) are being "
                f"received; this one ({size / MIB:.1f} MiB) would pass the "
                f"{self.budget_bytes / MIB:.0f} MiB they may use together: retry shortly",
                headers=((b"retry-after", str(RETRY_AFTER_S).encode()),),
            )
            return
        self.in_flight_bytes += size
        self.in_flight += 1
        try:
            await self.app(scope, receive, send)
        finally:
            self.in_flight_bytes -= size
            self.in_flight -= 1

    def _counted_size(self, scope: Scope) -> int:
        for name, value in scope.get("headers") or []:
            if name == b"content-length" and value.isdigit():
                return min(int(value), self.request_max_bytes)
        return self.request_max_bytes
