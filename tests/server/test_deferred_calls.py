"""Calls into console parts not built yet are held in order and made once it is whole."""

from __future__ import annotations

import threading

import pytest

from server.console.deferred import DeferredCalls


def test_held_calls_are_made_in_order_on_open_and_later_ones_at_once() -> None:
    calls = DeferredCalls()
    made: list[str] = []
    calls.call(lambda: made.append("job event"))
    calls.call(lambda: made.append("browser opened"))
    assert made == []
    calls.open()
    assert made == ["job event", "browser opened"]
    calls.call(lambda: made.append("later"))
    assert made[-1] == "later"
    with pytest.raises(AssertionError):
        calls.open()


def test_a_call_arriving_while_the_held_ones_are_made_comes_after_them() -> None:
    calls = DeferredCalls()
    made: list[int] = []
    arrived = threading.Event()

    def first() -> None:
        thread = threading.Thread(target=lambda: calls.call(lambda: made.append(3)))
        thread.start()
        thread.join(timeout=0.2)  # held: open() is still making the earlier calls
        arrived.set()
        made.append(1)

    calls.call(first)
    calls.call(lambda: made.append(2))
    calls.open()
    assert arrived.is_set() and made == [1, 2, 3]
