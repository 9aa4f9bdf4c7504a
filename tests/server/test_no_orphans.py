"""No orphans: generation workers and parse children end with the server however it ends
(SIGKILL included), and a start-up sweep ends the groups a killed server left behind."""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from server.core.process_guard import group_members, is_running, start_ticks
from server.core.settings import Settings
from server.jobs.runner import JobRunner
from server.jobs.worker_registry import RUN_DIR, WorkerRegistry
from server.storage import Store
from tests.server.served_console import ROOT, serve

GONE_WITHIN_S = 5.0


def _children() -> dict[int, list[int]]:
    tree: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                text = (entry / "stat").read_text()
            except OSError:
                continue
            ppid = int(text[text.rfind(")") + 2 :].split()[1])
            tree.setdefault(ppid, []).append(int(entry.name))
    return tree


def descendants(pid: int) -> set[int]:
    tree, found, todo = _children(), set(), [pid]
    while todo:
        for child in tree.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return {p for p in found if is_running(p)}


def wait_gone(pids: set[int], timeout: float = GONE_WITHIN_S) -> set[int]:
    deadline = time.monotonic() + timeout
    while (alive := {p for p in pids if is_running(p)}) and time.monotonic() < deadline:
        time.sleep(0.05)
    return alive


def test_sigkill_of_the_server_leaves_no_process_of_it(tmp_path: Path) -> None:
    # A fresh data dir: generation of the shipped parts starts at once, in a process group with a
    # forkserver and two pool workers.
    console = serve(
        tmp_path, generation_trials="20000", generation_workers="2", generation_preview_trials="0"
    )
    try:
        run_dir = console.data_dir / RUN_DIR
        deadline = time.monotonic() + 60
        while True:
            records = [json.loads(p.read_text()) for p in run_dir.glob("worker-*.json")]
            groups = {p for r in records for p in group_members(r["pid"])}
            if records and len(groups) >= 4:  # job process, forkserver, two workers (+ tracker)
                break
            assert time.monotonic() < deadline, f"no generation workers appeared: {groups}"
            time.sleep(0.2)
        ours = descendants(console.process.pid) | groups
        assert len(ours) >= 4
    except BaseException:
        console.stop()
        raise
    os.kill(console.process.pid, signal.SIGKILL)
    console.process.wait(10)
    left = wait_gone(ours)
    assert not left, f"still running {GONE_WITHIN_S} s after SIGKILL: {sorted(left)}"


def test_a_parse_child_dies_with_its_parent() -> None:
    # A middle process starts a child tied to it (as the server starts the mesh parser), then
    # is killed with SIGKILL: the child must follow.
    child_code = (
        "import sys, time; from server.core.process_guard import die_with_parent; "
        "die_with_parent(int(sys.argv[1])); print('armed', flush=True); time.sleep(60)"
    )
    middle_code = (
        "import os, subprocess, sys, time; "
        f"p = subprocess.Popen([sys.executable, '-c', {child_code!r}, str(os.getpid())]); "
        "print(p.pid, flush=True); time.sleep(60)"
    )
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    middle = subprocess.Popen(
        [sys.executable, "-c", middle_code], stdout=subprocess.PIPE, text=True, env=env
    )
    child = int(middle.stdout.readline())
    time.sleep(1.0)  # the child arms its parent-death signal at start
    assert is_running(child)
    middle.kill()
    middle.wait(10)
    assert not wait_gone({child}), "the child outlived its killed parent"


def _dead_pid() -> int:
    probe = subprocess.Popen(["true"])
    probe.wait()
    return probe.pid


def _record(registry: WorkerRegistry, pid: int, server_pid: int) -> None:
    record = {
        "pid": pid,
        "start_ticks": start_ticks(pid),
        "server_pid": server_pid,
        "server_start_ticks": start_ticks(server_pid),
        "role": "generation",
    }
    (registry.folder / f"worker-{pid}.json").write_text(json.dumps(record))


def test_start_up_sweeps_the_groups_of_a_dead_server_only(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, generation_workers=1)
    registry = WorkerRegistry(tmp_path)
    stale = subprocess.Popen(["sh", "-c", "sleep 60 & sleep 60"], start_new_session=True)
    other_server = subprocess.Popen(["sleep", "60"])
    kept = subprocess.Popen(["sh", "-c", "sleep 60 & sleep 60"], start_new_session=True)
    try:
        time.sleep(0.3)
        stale_group = set(group_members(stale.pid))
        assert len(stale_group) >= 2  # the shell and its sleeps
        _record(registry, stale.pid, _dead_pid())  # its server was killed
        _record(registry, kept.pid, other_server.pid)  # another live server's worker
        store = Store.from_settings(settings)
        try:
            JobRunner(store, settings).stop()  # constructing the runner sweeps
        finally:
            store.close()
        assert not wait_gone(stale_group), "the stale group was not ended"
        assert group_members(kept.pid), "a live server's worker was ended"
        assert [r.pid for r in registry.records()] == [kept.pid]
    finally:
        for group in (stale, kept):
            with contextlib.suppress(ProcessLookupError):
                os.killpg(group.pid, signal.SIGKILL)
        other_server.kill()
        for process in (stale, other_server, kept):
            process.wait(5)
