"""Which origins and Host names are the console's own (pure functions, no I/O but the
machine's own names read once).

A state-changing request or a websocket is the console's own when its `Origin` (or, without
one, its `Referer`) is the origin the request was sent to, or one configured in
ATCONSOLE_ALLOWED_ORIGINS. That alone would let a DNS-rebinding page (evil.example resolving
to 127.0.0.1) pass as same-origin, so the `Host` itself must be an IP address, `localhost`, a
name of this machine, the configured listen host or the host of an allowed origin.
"""

from __future__ import annotations

import ipaddress
import socket
from collections.abc import Iterable, Mapping
from functools import lru_cache
from urllib.parse import urlsplit

SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})
WILDCARD_HOSTS = frozenset({"", "0.0.0.0", "::"})
_DEFAULT_PORTS = {"http": 80, "https": 443}
_SCHEME_OF = {"http": "http", "https": "https", "ws": "http", "wss": "https"}


def split_origins(value: str) -> list[str]:
    """The comma-separated origins of a setting, blanks dropped."""
    return [o.strip() for o in value.split(",") if o.strip()]


def normalize_origin(origin: str) -> str:
    """'HTTP://Console.Example:443' -> 'http://console.example:443', 'https://x:443' ->
    'https://x'. ValueError for anything but http(s)://host[:port]."""
    try:
        parts = urlsplit(origin.strip())
        port = parts.port
    except ValueError as e:
        raise ValueError(f"not an origin (scheme://host[:port]): {origin!r}") from e
    if (
        parts.scheme not in _DEFAULT_PORTS
        or not parts.hostname
        or parts.path not in ("", "/")
        or parts.query
        or parts.fragment
        or parts.username is not None
    ):
        raise ValueError(f"not an origin (http(s)://host[:port]): {origin!r}")
    host = parts.hostname.lower()
    if ":" in host:
        host = f"[{host}]"
    if port is not None and port != _DEFAULT_PORTS[parts.scheme]:
        return f"{parts.scheme}://{host}:{port}"
    return f"{parts.scheme}://{host}"


def host_name(host_header: str) -> str:
    """The name of a Host header without its port: 'Example:8000' -> 'example', '[::1]:80' ->
    '::1'."""
    value = host_header.strip().lower()
    if value.startswith("["):
        return value[1 : value.find("]")] if "]" in value else value[1:]
    return value.rsplit(":", 1)[0] if value.count(":") == 1 else value


def _is_ip(name: str) -> bool:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return False
    return True


@lru_cache(maxsize=1)
def machine_names() -> frozenset[str]:
    """This machine's host name and fully qualified name, lower-case."""
    names = {socket.gethostname().lower()}
    try:
        names.add(socket.getfqdn().lower())
    except OSError:
        pass
    return frozenset(n for n in names if n)


class OriginPolicy:
    """Decides whether a request's Host and Origin are the console's own. `extra_origins` are
    normalised origins (see `normalize_origin`); `listen_host` is the configured bind address."""

    def __init__(self, extra_origins: Iterable[str] = (), listen_host: str = "127.0.0.1") -> None:
        self.extra_origins = frozenset(extra_origins)
        names = {"localhost", *machine_names()}
        names.update(host_name(urlsplit(o).netloc) for o in self.extra_origins)
        if listen_host not in WILDCARD_HOSTS:
            names.add(host_name(listen_host))
        self.host_names = frozenset(names)

    def host_refusal(self, host_header: str | None) -> str | None:
        """Why the Host header is not one of this console's names (None when it is)."""
        if not host_header:
            return "the request has no Host header"
        name = host_name(host_header)
        if _is_ip(name) or name in self.host_names or name.endswith(".localhost"):
            return None
        return (
            f"Host {name[:100]!r} is not a name of this console "
            "(add its origin to ATCONSOLE_ALLOWED_ORIGINS to serve it)"
        )

    def origin_refusal(self, scheme: str, headers: Mapping[str, str]) -> str | None:
        """Why a state-changing request or websocket (lower-case `headers`) does not come from
        the console's own pages (None when it does, or when it carries no browser marks at all:
        a script's request)."""
        try:
            own = normalize_origin(f"{_SCHEME_OF.get(scheme, scheme)}://{headers.get('host', '')}")
        except ValueError:
            return "the request's Host is not a valid host[:port]"
        allowed = self.extra_origins | {own}
        origin = headers.get("origin")
        if origin is not None:
            if origin.strip() == "null":
                return "Origin 'null' (a sandboxed page, a file or a redirect) is not the console"
            return self._compare(origin, allowed, "Origin")
        site = headers.get("sec-fetch-site")
        if site is not None and site not in ("same-origin", "none"):
            return f"a {site[:20]} request (Sec-Fetch-Site) without an Origin"
        referer = headers.get("referer")
        if referer:
            parts = urlsplit(referer)
            return self._compare(f"{parts.scheme}://{parts.netloc}", allowed, "Referer")
        return None

    @staticmethod
    def _compare(value: str, allowed: frozenset[str], header: str) -> str | None:
        try:
            origin = normalize_origin(value)
        except ValueError:
            return f"malformed {header} {value[:100]!r}"
        if origin in allowed:
            return None
        return f"{header} {origin[:100]!r} is not this console's origin"


__all__ = [
    "SAFE_METHODS",
    "OriginPolicy",
    "host_name",
    "normalize_origin",
    "split_origins",
]
