"""One user of the arm and hand at a time (server/safety/device_owner.py): in one process under
one lock, and across processes on one data directory through its lock file."""

from __future__ import annotations

import subprocess
import sys
import threading
from pathlib import Path

import pytest

from server.safety.device_owner import DeviceBusyError, DeviceOwner


def test_a_claim_is_refused_while_another_user_holds_the_devices() -> None:
    stopped: list[str] = []
    owner = DeviceOwner(on_claim=lambda: stopped.append("demo"))
    owner.claim("teleoperation")
    owner.claim("teleoperation")  # the holder may claim again
    with pytest.raises(DeviceBusyError, match="teleoperation is using the arm and hand"):
        owner.claim("a finger calibration")
    owner.release("a finger calibration")  # not the holder: nothing changes
    assert owner.holder == "teleoperation"
    owner.release("teleoperation")
    owner.claim("a finger calibration")
    assert owner.holder == "a finger calibration" and stopped == ["demo", "demo"]


def test_racing_claims_have_exactly_one_winner() -> None:
    owner = DeviceOwner()
    barrier = threading.Barrier(8)
    won: list[str] = []

    def claim(user: str) -> None:
        barrier.wait()
        try:
            owner.claim(user)
            won.append(user)
        except DeviceBusyError:
            pass

    threads = [threading.Thread(target=claim, args=(f"user-{i}",)) for i in range(8)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(won) == 1 and owner.holder == won[0]


def test_two_owners_on_one_data_dir_exclude_each_other(tmp_path: Path) -> None:
    console, other = DeviceOwner.in_data_dir(tmp_path), DeviceOwner.in_data_dir(tmp_path)
    console.claim("teleoperation")
    with pytest.raises(DeviceBusyError, match=r"teleoperation \(pid \d+\) is using"):
        other.claim("atconsole calibrate fingers")
    console.release("teleoperation")
    other.claim("atconsole calibrate fingers")
    with pytest.raises(DeviceBusyError, match="atconsole calibrate fingers"):
        console.claim("teleoperation")
    other.release("atconsole calibrate fingers")


def test_a_claim_in_another_process_is_seen_and_ends_with_it(tmp_path: Path) -> None:
    holder = subprocess.Popen(
        [
            sys.executable, "-c",
            "import sys; from server.safety.device_owner import DeviceOwner; "
            f"o = DeviceOwner.in_data_dir({str(tmp_path)!r}); o.claim('teleoperation'); "
            "print('held', flush=True); sys.stdin.readline()",
        ],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "held"
        mine = DeviceOwner.in_data_dir(tmp_path)
        with pytest.raises(DeviceBusyError, match=rf"teleoperation \(pid {holder.pid}\)"):
            mine.claim("a finger calibration")
    finally:
        holder.kill()
        holder.wait(timeout=10)
    mine.claim("a finger calibration")  # the kernel dropped the dead process's lock
    mine.release("a finger calibration")
