"""Generation on a real local Ray (2 CPUs): the same AT set as the process pool, worker death
retried (bounded), and clear errors when Ray is missing or its cluster cannot be reached."""

from __future__ import annotations

import os
import signal
import socket
import sys
from pathlib import Path

import pytest
import trimesh

pytest.importorskip("ray")

from sim.errors import ExecutorError  # noqa: E402
from sim.executors import ExecutorConfig, make_executor  # noqa: E402
from sim.generation import GenerationConfig, generate  # noqa: E402
from sim.ray_executor import MAX_RETRIES, RayExecutor, ray_session, start_ray  # noqa: E402
from sim.scene_spec import mesh_scene_spec  # noqa: E402
from tests.sim.test_generation import assert_same_set  # noqa: E402

# Enough for a set that is not empty under the fixture-and-tendon validation (the cube of
# tests/sim/test_generation.py, same seed).
SMALL = {"trials": 48, "keep": 2, "candidates": 12, "seed": 3, "workers": 2}


@pytest.fixture(scope="module")
def local_ray():
    with ray_session(None, 2):
        yield


def _die_first_times(marker: str, deaths: int) -> int:
    """Kills its own worker process the first `deaths` times (counted in `marker`)."""
    path = Path(marker)
    attempts = len(path.read_text()) if path.exists() else 0
    path.write_text("x" * (attempts + 1))
    if attempts < deaths:
        os.kill(os.getpid(), signal.SIGKILL)
    return attempts + 1


def test_ray_gives_the_process_pools_set(local_ray, tmp_path: Path) -> None:
    mesh = tmp_path / "cube.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(mesh)
    spec = mesh_scene_spec(mesh, mass=0.1, name="cube")
    pool = generate(spec, GenerationConfig(**SMALL))
    ray = generate(spec, GenerationConfig(**SMALL, executor=ExecutorConfig("ray")))
    assert pool.templates, "the comparison needs a set that is not empty"
    assert_same_set(ray, pool)
    assert ray.stats.workers == pool.stats.workers == 2


def test_a_worker_that_dies_is_retried_a_bounded_number_of_times(local_ray, tmp_path) -> None:
    import ray
    from ray import cloudpickle

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import tests
    executor = RayExecutor(None, 2)
    try:
        once = tmp_path / "once"
        assert executor.submit(_die_first_times, str(once), 1).result(timeout=120) == 2
        always = tmp_path / "always"
        with pytest.raises(Exception, match="(?i)worker|died|crash"):
            executor.submit(_die_first_times, str(always), 99).result(timeout=120)
        assert len(always.read_text()) == MAX_RETRIES + 1
    finally:
        executor.shutdown()
    assert ray.is_initialized(), "an executor inside a session leaves the session's Ray running"


def test_ray_not_installed_names_the_extra(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ExecutorError, match=r"pip install 'atconsole\[ray\]'"):
        make_executor(ExecutorConfig("ray"), 2)


def test_an_unreachable_cluster_names_its_address() -> None:
    with socket.socket() as s:  # a loopback port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    for address in (f"127.0.0.1:{port}", f"ray://127.0.0.1:{port}"):
        with pytest.raises(ExecutorError, match=f"cannot reach the Ray cluster at '{address}'"):
            start_ray(address, None)


def _total(values: list[int], offset: int) -> int:
    return sum(values) + offset


def test_a_shared_argument_is_stored_once_and_one_offs_do_not_pile_up(local_ray) -> None:
    from ray import cloudpickle

    from sim.ray_executor import STORED_ARGS

    cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers cannot import tests
    executor = RayExecutor(None, 2)
    try:
        shared = list(range(1000))
        futures = [executor.submit(_total, shared, k) for k in range(10)]
        assert [f.result(timeout=60) for f in futures] == [499500 + k for k in range(10)]
        assert len(executor._stored) == 1  # `shared` once; the ints travel inline
        one_offs = [executor.submit(_total, [k], 0) for k in range(3 * STORED_ARGS)]
        assert [f.result(timeout=60) for f in one_offs] == list(range(3 * STORED_ARGS))
        assert len(executor._stored) == STORED_ARGS
    finally:
        executor.shutdown()
