"""The tracking process's core: this process's threads leave it while reserved, and get it back."""

from __future__ import annotations

import os
import threading

import pytest

from server.teleop.core_reservation import CoreReservation

cores = sorted(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else []
pytestmark = pytest.mark.skipif(len(cores) < 2, reason="needs two cores and sched_setaffinity")


def _affinities() -> dict[int, set[int]]:
    out = {}
    for name in os.listdir("/proc/self/task"):
        try:
            out[int(name)] = set(os.sched_getaffinity(int(name)))
        except ProcessLookupError:
            pass
    return out


def test_every_thread_leaves_the_reserved_core_and_gets_it_back() -> None:
    before = set(os.sched_getaffinity(0))
    started, stop = threading.Event(), threading.Event()
    seen: list[set[int]] = []

    def waiter() -> None:  # a thread that exists before the reservation
        started.set()
        stop.wait(10)

    old = threading.Thread(target=waiter, daemon=True)
    old.start()
    started.wait(5)
    reservation = CoreReservation()
    try:
        assert reservation.reserve(cores[-1]) and reservation.reserved
        assert all(cores[-1] not in a and a for a in _affinities().values()), _affinities()
        late = threading.Thread(target=lambda: seen.append(set(os.sched_getaffinity(0))))
        late.start()  # started meanwhile: inherits the reduced set
        late.join(5)
        assert seen == [before - {cores[-1]}]
        assert not reservation.reserve(cores[0])  # one at a time
    finally:
        reservation.release()
        stop.set()
    assert not reservation.reserved
    assert all(a == before for a in _affinities().values())
    old.join(5)


def test_a_core_the_process_may_not_use_or_its_only_one_is_not_reserved() -> None:
    reservation = CoreReservation()
    assert not reservation.reserve(max(cores) + 1000)
    only = {cores[0]}
    os.sched_setaffinity(0, only)
    try:
        assert not reservation.reserve(cores[0])  # it would leave this thread nowhere to run
    finally:
        os.sched_setaffinity(0, set(cores))
    assert not reservation.reserved


def test_threads_started_since_run_before_the_ones_that_were_there() -> None:
    """The tracking process's camera thread goes before the model's threads on their core."""
    from server.teleop.core_reservation import (
        MODEL_NICENESS,
        favour_threads_started_since,
        thread_ids,
    )

    ready, stop = threading.Event(), threading.Event()
    ids: dict[str, int] = {}

    def run(name: str) -> None:
        ids[name] = threading.get_native_id()
        ready.set()
        stop.wait(10)

    model = threading.Thread(target=run, args=("model",), daemon=True)
    model.start()
    ready.wait(5)
    before = thread_ids()
    ready.clear()
    camera = threading.Thread(target=run, args=("camera",), daemon=True)
    camera.start()
    ready.wait(5)
    niceness = {name: os.getpriority(os.PRIO_PROCESS, tid) for name, tid in ids.items()}
    try:
        assert favour_threads_started_since({ids["model"]} & before) == 1
        assert os.getpriority(os.PRIO_PROCESS, ids["model"]) == niceness["model"] + MODEL_NICENESS
        assert os.getpriority(os.PRIO_PROCESS, ids["camera"]) == niceness["camera"]
    finally:
        stop.set()
        model.join(5)
        camera.join(5)
