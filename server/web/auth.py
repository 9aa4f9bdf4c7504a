"""The console's one auth boundary: an optional shared token on every page, API call and the
relayed viewer websocket (viser itself listens on 127.0.0.1 only and has no auth)."""

from __future__ import annotations

import hmac
from http.cookies import SimpleCookie
from urllib.parse import parse_qsl, quote, urlencode

from server.web.asgi import ASGIApp, Message, Receive, Scope, Send, header_map, send_json_error

COOKIE = "atconsole_token"
QUERY_PARAMETER = "token"


class TokenAuth:
    """Require `token` (ATCONSOLE_AUTH_TOKEN) as `Authorization: Bearer <token>`, the cookie
    `atconsole_token`, or once as `?token=<token>`.

    A page or GET opened with `?token=` is answered with a redirect to the same URL without it
    that sets the cookie, so the token leaves the address bar, the history and later Referer
    headers; a websocket may carry it in its URL (it has no cookie jar of its own in scripts).
    """

    def __init__(self, app: ASGIApp, token: str) -> None:
        self.app, self.token = app, token

    def _presented(self, scope: Scope) -> tuple[str | None, bool]:
        headers = header_map(scope)
        auth = headers.get("authorization", "")
        if auth.lower().startswith("bearer "):
            return auth[7:].strip(), False
        query = _query(scope)
        tokens = [v for k, v in query if k == QUERY_PARAMETER]
        if tokens:
            return tokens[0], True
        try:
            cookie = SimpleCookie(headers.get("cookie", ""))
        except Exception:  # http.cookies.CookieError: a malformed header carries no token
            return None, False
        return (cookie[COOKIE].value if COOKIE in cookie else None), False

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] not in ("http", "websocket"):
            await self.app(scope, receive, send)
            return
        presented, from_query = self._presented(scope)
        if presented is None or not hmac.compare_digest(presented.encode(), self.token.encode()):
            detail = (
                "authentication required: send 'Authorization: Bearer <token>' "
                "or open the console once with ?token=<token>"
            )
            await send_json_error(scope, send, 401, detail)
            return
        if not from_query or scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        cookie = self._cookie(scope)
        if scope.get("method") in ("GET", "HEAD"):
            await _redirect_without_token(scope, send, cookie)
            return

        async def send_with_cookie(message: Message) -> None:
            if message["type"] == "http.response.start":
                message = {
                    **message,
                    "headers": [*message.get("headers", []), (b"set-cookie", cookie)],
                }
            await send(message)

        await self.app(scope, receive, send_with_cookie)

    def _cookie(self, scope: Scope) -> bytes:
        secure = "; Secure" if scope.get("scheme") == "https" else ""
        return f"{COOKIE}={self.token}; Path=/; HttpOnly; SameSite=Strict{secure}".encode()


def _query(scope: Scope) -> list[tuple[str, str]]:
    return parse_qsl(scope.get("query_string", b"").decode("latin-1"), keep_blank_values=True)


async def _redirect_without_token(scope: Scope, send: Send, cookie: bytes) -> None:
    path = "/" + scope.get("path", "/").lstrip("/")  # never '//host': that would leave the site
    rest = urlencode([(k, v) for k, v in _query(scope) if k != QUERY_PARAMETER])
    location = quote(path) + (f"?{rest}" if rest else "")
    await send(
        {
            "type": "http.response.start",
            "status": 303,
            "headers": [
                (b"location", location.encode("latin-1")),
                (b"set-cookie", cookie),
                (b"cache-control", b"no-store"),
                (b"content-length", b"0"),
            ],
        }
    )
    await send({"type": "http.response.body", "body": b""})


__all__ = ["COOKIE", "TokenAuth"]
