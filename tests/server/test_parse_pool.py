"""The upload parser's pool (queue, then ParseQueueFullError) and the child's own CPU-time and
memory limits, which refuse a mesh by the work it costs, not by the wall clock."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest
import trimesh

from server.uploads.mesh_probe import _failure
from server.uploads.parse_pool import ParsePool, ParseQueueFullError
from tests.server.served_console import ROOT


def _box(path: Path) -> Path:
    trimesh.creation.box((0.05, 0.04, 0.03)).export(path)
    return path


def test_the_pool_queues_then_refuses_with_a_retry_time() -> None:
    async def scenario() -> None:
        pool = ParsePool(slots=1, queue=1, cpu_s=30, memory_mb=1024)
        release = asyncio.Event()

        async def hold() -> None:
            async with pool.admission():
                await release.wait()

        holders = [asyncio.create_task(hold()) for _ in range(2)]
        await asyncio.sleep(0)
        assert pool.admitted == 2
        with pytest.raises(
            ParseQueueFullError, match=r"parsing 2 uploads already .* retry in"
        ) as full:
            async with pool.admission():
                pass
        assert full.value.retry_after_s >= 1
        release.set()
        await asyncio.gather(*holders)
        assert pool.admitted == 0

    asyncio.run(scenario())


def test_queued_parses_all_finish(tmp_path: Path) -> None:
    paths = [_box(tmp_path / f"p{i}.stl") for i in range(4)]

    async def scenario() -> list[int]:
        pool = ParsePool(slots=2, queue=8, cpu_s=30, memory_mb=1024)

        async def one(path: Path) -> int:
            async with pool.admission():
                return (await pool.probe(path, "m")).faces

        return await asyncio.gather(*(one(p) for p in paths))

    assert asyncio.run(scenario()) == [12] * 4


def _limited_child(body: str) -> subprocess.CompletedProcess:
    code = f"from server.uploads.mesh_probe import _limit_self\n{body}"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60
    )


def test_a_parse_that_spins_is_stopped_by_its_cpu_limit() -> None:
    done = _limited_child("_limit_self(0.5, 1024)\nwhile True:\n    pass\n")
    assert done.returncode == -signal.SIGXCPU
    assert "used more than 0.5 s of CPU time" in _failure(done.returncode, done.stderr, 0.5, 1024)


def test_a_parse_that_allocates_too_much_gets_a_memory_error() -> None:
    done = _limited_child("_limit_self(30, 64)\nblock = bytearray(512 * 1024 * 1024)\n")
    assert done.returncode == 1 and "MemoryError" in done.stderr
    assert "ran out of memory (limit 64 MB)" in _failure(done.returncode, done.stderr, 30, 64)
