"""The control lease: held by a credential, never a name; a connected console keeps control with
no renewal from a server thread, a disconnected one loses it when its lease runs out, an API
client's lapses unless renewed."""

from __future__ import annotations

import threading

import pytest

from server.safety.lease import ControlError, ControlLease, new_credential

ONE, TWO = new_credential(), new_credential()  # two consoles' per-connection secrets


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_a_connected_console_keeps_control_until_it_disconnects() -> None:
    clock, connected, lost = FakeClock(), {ONE}, []
    lease = ControlLease(on_lost=lost.append, clock=clock, connected=lambda: set(connected))
    lease.request(ONE, "console-1", lease_s=1.0)
    clock.now += 30.0  # no renewal at all, for many leases (a stalled server thread)
    assert lease.holder().name == "console-1" and lost == []
    with pytest.raises(ControlError, match="console-1 holds control"):
        lease.request(TWO, "console-2")
    connected.clear()  # the browser went away: the lease it has left still runs
    assert lease.holder().name == "console-1"
    clock.now += 1.01
    assert lease.holder() is None and lost == ["console-1"]
    assert lease.request(TWO, "console-2").credential == TWO


def test_an_api_client_lease_lapses_without_renewal() -> None:
    clock, lost = FakeClock(), []
    lease = ControlLease(on_lost=lost.append, clock=clock, connected=lambda: {ONE})
    credential = lease.request(None, "operator", lease_s=0.5).credential
    clock.now += 0.4
    lease.renew(credential)
    clock.now += 0.4
    assert lease.holder().name == "operator"
    clock.now += 0.2
    assert lease.holder() is None and lost == ["operator"]


def test_control_is_the_credential_not_the_name() -> None:
    lease = ControlLease()
    holder = lease.request(None, "operator")
    assert len(holder.credential) >= 40 and holder.credential not in repr(holder)
    with pytest.raises(ControlError, match="operator holds control"):
        lease.request(None, "operator")  # the holder's name without its credential: refused
    assert lease.request(holder.credential).credential == holder.credential  # a renewal
    shown = lease.as_dict(None)
    assert shown["holder"]["name"] == "operator" and not shown["you_hold_control"]
    assert holder.credential not in str(shown)
    for presented in (None, "operator", "console-0", "api", holder.credential[:-1] + "x"):
        with pytest.raises(ControlError, match="operator holds control"):
            lease.check(presented, "enabling motion")
        with pytest.raises(ControlError):
            lease.renew(presented)
        assert not lease.release(presented) and lease.holds(holder.credential)
    lease.check(holder.credential, "enabling motion")
    assert lease.as_dict(holder.credential)["you_hold_control"]
    assert lease.release(holder.credential) and lease.holder() is None
    again = lease.request(None, "operator")  # the same name later: a new credential
    assert again.credential != holder.credential
    with pytest.raises(ControlError):
        lease.check(holder.credential, "enabling motion")


def test_the_watcher_ends_a_disconnected_console_lease_on_time() -> None:
    connected = {ONE}
    lost = threading.Event()
    lease = ControlLease(on_lost=lambda name: lost.set(), connected=lambda: set(connected))
    lease.start()
    try:
        lease.request(ONE, "console-1", lease_s=0.2)
        assert not lost.wait(0.6)  # connected: renewed by the watcher at each expiry
        connected.clear()
        assert lost.wait(2.0)  # lapses within one lease of the disconnect (bounded wait)
        assert lease.holder() is None
    finally:
        lease.stop()
