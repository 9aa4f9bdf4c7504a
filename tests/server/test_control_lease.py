"""The control lease: a connected console keeps control with no renewal from a server thread,
a disconnected one loses it when its lease runs out, an API client's lapses unless renewed."""

from __future__ import annotations

import threading

import pytest

from server.safety.lease import ControlError, ControlLease


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_a_connected_console_keeps_control_until_it_disconnects() -> None:
    clock, connected, lost = FakeClock(), {"console-1"}, []
    lease = ControlLease(on_lost=lost.append, clock=clock, connected=lambda: set(connected))
    lease.request("console-1", lease_s=1.0)
    clock.now += 30.0  # no renewal at all, for many leases (a stalled server thread)
    assert lease.holder().client == "console-1" and lost == []
    with pytest.raises(ControlError, match="holds control"):
        lease.request("console-2")
    connected.clear()  # the browser went away: the lease it has left still runs
    assert lease.holder().client == "console-1"
    clock.now += 1.01
    assert lease.holder() is None and lost == ["console-1"]
    assert lease.request("console-2").client == "console-2"


def test_an_api_client_lease_lapses_without_renewal() -> None:
    clock, lost = FakeClock(), []
    lease = ControlLease(on_lost=lost.append, clock=clock, connected=lambda: {"console-1"})
    lease.request("operator", lease_s=0.5)
    clock.now += 0.4
    lease.renew("operator")
    clock.now += 0.4
    assert lease.holder().client == "operator"
    clock.now += 0.2
    assert lease.holder() is None and lost == ["operator"]


def test_the_watcher_ends_a_disconnected_console_lease_on_time() -> None:
    connected = {"console-1"}
    lost = threading.Event()
    lease = ControlLease(on_lost=lambda client: lost.set(), connected=lambda: set(connected))
    lease.start()
    try:
        lease.request("console-1", lease_s=0.2)
        assert not lost.wait(0.6)  # connected: renewed by the watcher at each expiry
        connected.clear()
        assert lost.wait(2.0)  # lapses within one lease of the disconnect (bounded wait)
        assert lease.holder() is None
    finally:
        lease.stop()
