"""The console's motion latch: pure transitions (property-tested), its file, and that no fault
is lost when many threads report them at once."""

from __future__ import annotations

import json
import os
import subprocess
import threading
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from server.safety.latch import (
    MAX_FAULT_LOG,
    LatchError,
    LatchFile,
    LatchState,
    MotionLatch,
    clear_fault,
    press_estop,
    rearm,
    report_fault,
)
from server.safety.latch_file import FILE_BYTES

operations = st.lists(
    st.tuples(
        st.sampled_from(["estop", "fault", "rearm", "clear"]),
        st.booleans(),  # deadman held
        st.text(max_size=8),
    ),
    max_size=40,
)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(operations)
def test_only_an_explicit_release_with_the_deadman_released_unlatches(ops) -> None:
    state, now = LatchState(), 0.0
    estop = fault = False
    faults = estops = 0
    for op, deadman, text in ops:
        now += 1.0
        before = state
        if op == "estop":
            state, estop, estops = press_estop(state, text or None, now), True, estops + 1
        elif op == "fault":
            state, fault, faults = report_fault(state, text, now), True, faults + 1
        elif op == "rearm":
            state, refusal = rearm(state, deadman, now)
            assert (refusal is not None) == (before.estop and deadman)
            estop = estop and deadman
        else:
            state, refusal = clear_fault(state, deadman, now)
            assert (refusal is not None) == (before.fault is not None and deadman)
            fault = fault and deadman
        assert state.estop == estop and (state.fault is not None) == fault
        assert state.engaged == (estop or fault)
        assert state.estop_count == estops and state.fault_count == faults
        assert len(state.faults) <= MAX_FAULT_LOG
        assert LatchState.from_dict(json.loads(json.dumps(state.as_dict()))) == state


def test_the_first_fault_is_the_reason_and_every_one_is_counted() -> None:
    state = report_fault(LatchState(), "arm link lost", 1.0)
    state = report_fault(state, "hand unplugged", 2.0)
    assert state.fault == "arm link lost" and state.faults == ("arm link lost", "hand unplugged")
    assert "driver fault latched: arm link lost" in state.reason()
    assert press_estop(state, "console-1", 3.0).reason().startswith("e-stop latched by console-1")


def test_the_file_restores_the_latch_and_an_unreadable_one_latches(tmp_path: Path) -> None:
    latch = MotionLatch.in_data_dir(tmp_path)
    assert not latch.engaged
    latch.press_estop("console-2")
    again = MotionLatch.in_data_dir(tmp_path)  # a new process on the same data dir
    assert again.state.estop and again.state.estop_by == "console-2"
    with pytest.raises(LatchError, match="release the enable switch"):
        again.rearm(deadman_held=True)
    again.rearm(deadman_held=False)
    assert not MotionLatch.in_data_dir(tmp_path).engaged
    path = tmp_path / "motion_latch.json"
    path.write_text("{not json")
    broken = MotionLatch(LatchFile(path))
    assert broken.engaged and "unreadable" in broken.state.fault
    path.write_text(json.dumps({"estop": "yes"}))
    assert MotionLatch(LatchFile(path)).engaged
    assert not list(tmp_path.glob(".motion_latch.json.*"))  # no temporary file left behind


def test_listeners_see_the_newest_state_and_a_failing_one_does_not_stop_the_others() -> None:
    latch, seen = MotionLatch(), []

    def broken(_state: LatchState) -> None:
        raise RuntimeError("listener bug")

    latch.subscribe(broken)
    latch.subscribe(lambda state: seen.append(state.engaged))
    latch.press_estop()
    latch.rearm(deadman_held=False)
    assert seen == [False, True, False]


def test_no_fault_is_lost_when_many_threads_report_them(tmp_path: Path) -> None:
    latch = MotionLatch.in_data_dir(tmp_path)
    engaged_seen: list[bool] = []
    latch.subscribe(lambda state: engaged_seen.append(state.engaged))
    threads, per_thread = 16, 25
    start = threading.Barrier(threads + 1)
    clears = 0

    def reporter(i: int) -> None:
        start.wait()
        for k in range(per_thread):
            state = latch.report_fault(f"thread {i} fault {k}")
            assert state.fault is not None  # latched the moment it was reported

    workers = [threading.Thread(target=reporter, args=(i,)) for i in range(threads)]
    for w in workers:
        w.start()
    start.wait()
    while any(w.is_alive() for w in workers):  # an operator clearing meanwhile
        latch.clear_fault(deadman_held=False)
        clears += 1
    for w in workers:
        w.join()
    state = latch.state
    assert state.fault_count == threads * per_thread
    assert clears > 0 and engaged_seen[-1] == state.engaged
    stored = MotionLatch.in_data_dir(tmp_path).state
    assert stored == state  # what is on disk is the newest state
    latch.report_fault("after the storm")
    assert MotionLatch.in_data_dir(tmp_path).state.fault is not None


@pytest.mark.parametrize(
    ("content", "reason"),
    [
        (b"\xff\xfe{not utf-8", "not UTF-8"),
        (b"[" * 100_000 + b"]" * 100_000, "nested too deeply"),
        (json.dumps({"estop": "yes"}).encode(), "malformed"),
        (json.dumps([1, 2]).encode(), "not a JSON object"),
        (json.dumps("estop").encode(), "not a JSON object"),
        (b"{not json", "not JSON"),
    ],
)
def test_every_unreadable_file_starts_latched_with_the_reason(
    tmp_path: Path, content: bytes, reason: str
) -> None:
    (tmp_path / "motion_latch.json").write_bytes(content)
    latch = MotionLatch.in_data_dir(tmp_path)
    assert latch.engaged and "unreadable" in latch.state.fault and reason in latch.state.fault


def test_a_directory_in_place_of_the_file_starts_latched_and_cannot_be_rearmed(
    tmp_path: Path,
) -> None:
    (tmp_path / "motion_latch.json").mkdir()
    latch = MotionLatch.in_data_dir(tmp_path)
    assert latch.engaged and "cannot be read" in latch.state.fault
    assert latch.persist_error is not None and not latch.as_dict()["stored"]
    with pytest.raises(LatchError, match="cannot be stored"):
        latch.clear_fault(deadman_held=False)
    assert latch.engaged


def test_stale_temporaries_are_removed_at_start(tmp_path: Path) -> None:
    stale = tmp_path / ".motion_latch.json.1234.5678"
    stale.write_bytes(b"")  # a 0-byte temporary a full disk left behind
    MotionLatch.in_data_dir(tmp_path)
    assert not stale.exists()


def test_a_failed_store_is_reported_and_blocks_release_until_it_is_stored(tmp_path: Path) -> None:
    latch = MotionLatch.in_data_dir(tmp_path)
    path = tmp_path / "motion_latch.json"
    assert path.stat().st_size == FILE_BYTES  # pre-sized at start
    path.unlink()
    path.mkdir()  # from now on the data directory cannot store the latch (a real failure)
    state = latch.press_estop("console-1")
    assert state.estop and latch.engaged  # latched in memory all the same
    shown = latch.as_dict()
    assert not shown["stored"] and "cannot be stored" in shown["persist_error"]
    with pytest.raises(LatchError, match="cannot be stored"):
        latch.rearm(deadman_held=False)
    assert latch.engaged and latch.storable_reason() is not None
    path.rmdir()  # the disk can store it again: the next look stores the newest state
    assert latch.storable_reason() is None
    assert MotionLatch.in_data_dir(tmp_path).state.estop  # stored latched
    latch.rearm(deadman_held=False)
    assert not MotionLatch.in_data_dir(tmp_path).engaged


@pytest.fixture
def small_tmpfs(tmp_path: Path):
    mount = tmp_path / "small"
    mount.mkdir()
    result = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", "size=1m", "tmpfs", str(mount)], capture_output=True
    )
    if result.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {result.stderr.decode().strip()}")
    try:
        yield mount
    finally:
        subprocess.run(["umount", str(mount)], check=False)


def test_an_estop_on_a_full_disk_is_stored(small_tmpfs: Path) -> None:
    latch = MotionLatch.in_data_dir(small_tmpfs)
    filler = small_tmpfs / "filler"
    with pytest.raises(OSError, match="No space left"), filler.open("wb") as f:
        while True:  # fill the disk (a 1 MiB tmpfs: a few writes)
            f.write(b"x" * 65536)
            f.flush()
            os.fsync(f.fileno())
    latch.press_estop("console-1")
    assert latch.persist_error is None  # the pre-sized file took it
    restarted = MotionLatch.in_data_dir(small_tmpfs)
    assert restarted.state.estop and restarted.state.estop_by == "console-1"
    assert not list(small_tmpfs.glob(".motion_latch.json.*"))
