"""Where the console may listen: refuse to expose real devices without the auth token.

`atconsole serve` calls `check_exposure(settings)` before it binds: with any real (not
simulated) driver configured, a bind address that is not loopback and no
ATCONSOLE_AUTH_TOKEN, anyone who can reach the address could move the robot, so it refuses
with a message naming the settings. Exposed simulated devices only get a warning that says how
to set the token (the Docker image binds 0.0.0.0).
"""

from __future__ import annotations

import ipaddress

from drivers import parse_driver_spec
from drivers.errors import DriverConfigError
from server.core.settings import Settings
from server.errors import ConsoleError

SIMULATED_TYPES: dict[str, frozenset[str]] = {
    "arm": frozenset({"sim"}),
    "hand": frozenset({"sim"}),
    "glove": frozenset({"replay"}),
    "camera": frozenset({"demo", "replay"}),
}
"""Driver types that drive no real device, per kind."""

TOKEN_HINT = (
    "set ATCONSOLE_AUTH_TOKEN to a long random secret, e.g. "
    "ATCONSOLE_AUTH_TOKEN=$(openssl rand -hex 24) (Docker: docker run -e "
    "ATCONSOLE_AUTH_TOKEN=... ), then open the console once with /?token=<the secret>"
)


MIN_TOKEN_CHARS = 16


class ServeRefusedError(ConsoleError):
    """The console would expose real devices without authentication."""


def is_loopback(host: str) -> bool:
    """True for localhost and loopback addresses (127.0.0.0/8, ::1)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip().strip("[]")).is_loopback
    except ValueError:
        return False


def real_drivers(settings: Settings) -> list[str]:
    """The configured drivers that are real devices, as "ATCONSOLE_<KIND>_DRIVER (type)"."""
    found = []
    for kind, spec in (
        ("arm", settings.arm_driver),
        ("hand", settings.hand_driver),
        ("glove", settings.glove_driver),
        ("camera", settings.camera_driver),
    ):
        if kind == "camera" and not spec.strip():
            continue  # no camera
        try:
            type_name = str(parse_driver_spec(spec, kind).get("type", ""))
        except DriverConfigError:
            type_name = spec.strip()  # unparsable: treat it as real, the safe side
        if type_name not in SIMULATED_TYPES[kind]:
            found.append(f"ATCONSOLE_{kind.upper()}_DRIVER ({type_name or 'no type'})")
    return found


def check_exposure(settings: Settings, host: str | None = None) -> str | None:
    """Raise ServeRefusedError for a token shorter than MIN_TOKEN_CHARS and for real devices
    exposed without a token; return a warning for
    exposed simulated ones (None when bound to loopback or protected by the token)."""
    host = settings.host if host is None else host
    token = settings.auth_token
    if token and len(token) < MIN_TOKEN_CHARS:
        raise ServeRefusedError(
            f"refusing to serve: ATCONSOLE_AUTH_TOKEN has {len(token)} characters, at least "
            f"{MIN_TOKEN_CHARS} are needed (a short token is guessed); {TOKEN_HINT}"
        )
    if is_loopback(host) or token:
        return None
    real = real_drivers(settings)
    if real:
        raise ServeRefusedError(
            f"refusing to serve on {host}:{settings.port} without ATCONSOLE_AUTH_TOKEN: real "
            f"devices are configured ({', '.join(real)}) and anyone who can reach this address "
            f"could move them. Either {TOKEN_HINT}, or listen on loopback only "
            f"(ATCONSOLE_HOST=127.0.0.1)."
        )
    return (
        f"the console on {host}:{settings.port} has no ATCONSOLE_AUTH_TOKEN: anyone who can "
        f"reach it can use it (simulated devices only). To require a token, {TOKEN_HINT}."
    )
