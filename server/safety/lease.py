"""One operator in control: a lease on the console's motion controls, held by a credential.

A client (a browser console, or an API client) requests control; the holder is known by an
unguessable credential (a new one for each API grant, a browser console's per-connection
secret), never by its name, which is for display only. While it holds control, only the
credential's bearer may start teleoperation, enable motion, clutch, re-arm, clear faults,
calibrate or register the cell. Everyone may always press the e-stop, stop teleoperation and
see who holds control (its name). The lease lasts at most MAX_LEASE_S and must be renewed: a
browser console's runs on for as long as its connection is alive (`connected()` gives the
connected consoles' credentials; a dropped or silent connection is closed within 2 s by the
websocket pings of the relay), an API client renews its own. A console's lease
is checked when it runs out, by the watcher thread, so a busy server thread cannot end it.
When the holder releases control or its lease lapses, `on_lost(name)` runs (the console
releases the deadman then).
"""

from __future__ import annotations

import hmac
import logging
import secrets
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

from server.errors import ConsoleError

logger = logging.getLogger(__name__)

MAX_LEASE_S = 2.0
DEFAULT_LEASE_S = 1.0


class ControlError(ConsoleError):
    """A control request was refused: someone else holds control, or nobody does."""


@dataclass(frozen=True)
class ControlHolder:
    """Who holds control: its `credential` (secret: never shown or logged), a display `name`,
    since when (wall-clock s) and until when the lease runs (monotonic s)."""

    credential: str = field(repr=False)
    name: str
    since: float
    expires: float
    lease_s: float

    def as_dict(self, now: float) -> dict[str, Any]:
        """For display: everything but the credential."""
        return {
            "name": self.name,
            "since": self.since,
            "lease_s": self.lease_s,
            "expires_in_s": max(0.0, self.expires - now),
        }


def new_credential() -> str:
    """An unguessable control credential (256 random bits, URL-safe text)."""
    return secrets.token_urlsafe(32)


def same_credential(presented: str | None, held: str) -> bool:
    return presented is not None and hmac.compare_digest(presented.encode(), held.encode())


class ControlLease:
    """Thread-safe holder of control with a lapsing lease; a watcher thread ends lapsed
    leases on time (`start()`/`stop()`; without it they lapse when next looked at)."""

    def __init__(
        self,
        on_lost: Callable[[str], None] = lambda name: None,
        clock: Callable[[], float] = time.monotonic,
        connected: Callable[[], set[str]] = set,
    ) -> None:
        self._on_lost, self._clock, self._connected = on_lost, clock, connected
        self._cond = threading.Condition()
        self._holder: ControlHolder | None = None
        self._thread: threading.Thread | None = None
        self._stopping = False

    # -- life cycle ------------------------------------------------------------------------

    def start(self) -> None:
        with self._cond:
            if self._thread is not None:
                return
            self._stopping = False
            self._thread = threading.Thread(target=self._watch, name="control-lease", daemon=True)
            self._thread.start()

    def stop(self) -> None:
        with self._cond:
            self._stopping = True
            self._cond.notify_all()
            thread, self._thread = self._thread, None
        if thread is not None:
            thread.join(timeout=2.0)

    # -- requests --------------------------------------------------------------------------

    def request(
        self, credential: str | None = None, name: str | None = None,
        lease_s: float = DEFAULT_LEASE_S,
    ) -> ControlHolder:  # fmt: skip
        """Take control (or renew it, for the holder presenting its `credential`); the holder
        is returned with its credential: `credential` if given (a console's own secret, which
        the server made), else a new one. ControlError if another credential holds it."""
        lease_s = _checked_lease(lease_s)
        with self._cond:
            lost = self._lapse_locked()
            holder = self._holder
            if holder is not None and not same_credential(credential, holder.credential):
                raise ControlError(
                    f"{holder.name} holds control: ask them to release it (it lapses within "
                    f"{MAX_LEASE_S:g} s of their console going away)"
                )
            now = self._clock()
            since = holder.since if holder is not None else time.time()
            held = holder.credential if holder is not None else credential or new_credential()
            label = name or (holder.name if holder is not None else "an API client")
            self._holder = ControlHolder(held, label, since, now + lease_s, lease_s)
            self._cond.notify_all()
            new = self._holder
        if lost is not None:
            self._lost(lost)
        if holder is None:
            logger.info("control taken by %s", new.name)
        return new

    def renew(self, credential: str | None, lease_s: float | None = None) -> ControlHolder:
        """Extend the holder's lease; ControlError unless `credential` holds control."""
        with self._cond:
            holder = self._holder
            if (
                holder is None
                or not same_credential(credential, holder.credential)
                or holder.expires < self._clock()
            ):
                raise ControlError("renewal refused: this credential does not hold control")
            lease = holder.lease_s if lease_s is None else _checked_lease(lease_s)
            self._holder = replace(holder, expires=self._clock() + lease, lease_s=lease)
            return self._holder

    def release(self, credential: str | None) -> bool:
        """Give up control; True if `credential` held it (False, harmlessly, otherwise)."""
        with self._cond:
            holder = self._holder
            if holder is None or not same_credential(credential, holder.credential):
                return False
            self._holder = None
            self._cond.notify_all()
        logger.info("control released by %s", holder.name)
        self._lost(holder.name)
        return True

    def holder(self) -> ControlHolder | None:
        """The current holder (a lapsed lease ends here if the watcher has not yet)."""
        with self._cond:
            lost = self._lapse_locked()
            holder = self._holder
        if lost is not None:
            self._lost(lost)
        return holder

    def holds(self, credential: str | None) -> bool:
        holder = self.holder()
        return holder is not None and same_credential(credential, holder.credential)

    def check(self, credential: str | None, action: str) -> None:
        """ControlError unless `credential` holds control (the message names the holder)."""
        holder = self.holder()
        if holder is None:
            raise ControlError(f"{action} refused: take control first (nobody holds it)")
        if not same_credential(credential, holder.credential):
            raise ControlError(f"{action} refused: {holder.name} holds control")

    def as_dict(self, credential: str | None = None) -> dict[str, Any]:
        """Who holds control, for display (never the credential); `you_hold_control` for
        the caller presenting `credential`."""
        holder = self.holder()
        return {
            "holder": holder.as_dict(self._clock()) if holder else None,
            "max_lease_s": MAX_LEASE_S,
            "you_hold_control": holder is not None
            and same_credential(credential, holder.credential),
        }

    # -- internals ---------------------------------------------------------------------------

    def _lapse_locked(self) -> str | None:
        holder = self._holder
        if holder is not None and holder.expires < self._clock():
            if holder.credential in self._connected():  # a connected console keeps control
                self._holder = replace(holder, expires=self._clock() + holder.lease_s)
                return None
            self._holder = None
            logger.warning("control lease of %s lapsed", holder.name)
            return holder.name
        return None

    def _lost(self, name: str) -> None:
        try:
            self._on_lost(name)
        except Exception:  # the lease must end even if the callback fails
            logger.exception("control: on_lost(%s) failed", name)

    def _watch(self) -> None:
        while True:
            with self._cond:
                if self._stopping:
                    return
                holder = self._holder
                timeout = None if holder is None else max(0.0, holder.expires - self._clock())
                self._cond.wait(timeout if timeout is None else timeout + 0.005)
                if self._stopping:
                    return
                lost = self._lapse_locked()
            if lost is not None:
                self._lost(lost)


def _checked_lease(lease_s: float) -> float:
    lease = float(lease_s)
    if not 0.0 < lease <= MAX_LEASE_S:
        raise ControlError(f"lease_s must be in (0, {MAX_LEASE_S:g}] s, got {lease_s!r}")
    return lease
