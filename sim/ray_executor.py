"""Generation's tasks as Ray tasks: on a local Ray started for the run, or on a running cluster.

Ray is imported only here and only when this executor is chosen (the extra `atconsole[ray]`).
A task whose worker process dies is run again, at most MAX_RETRIES times; a task that raises is
not (the simulation is deterministic: it would raise again)."""

from __future__ import annotations

import logging
import os
import socket
from collections import OrderedDict
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from contextlib import contextmanager
from types import ModuleType
from typing import Any

from sim.errors import ExecutorError

MAX_RETRIES = 2
STORED_ARGS = 8
# Each Ray task costs scheduling and hand-over in the raylet and the driver, which on a machine
# whose cores all run tasks compete with the tasks themselves: 64 samples a task (about 0.6 s of
# a worker) gave 122-129 trials/s on 2 CPUs where 16 gave 101-117 (the pool: 125-137 at 16).
SAMPLES_PER_TASK = 64
PROBE_S = 5.0  # how long the cluster's address may take to accept a connection
INSTALL_HINT = "pip install 'atconsole[ray]'"


def import_ray() -> ModuleType:
    try:
        import ray
    except ImportError as e:
        raise ExecutorError(
            f"the ray executor needs Ray, which is not installed: {INSTALL_HINT}"
        ) from e
    return ray


def start_ray(address: str | None, workers: int | None) -> bool:
    """Connect to the cluster at `address`, or start a local Ray with `workers` CPUs (None = all
    cores); nothing if this process is connected already. True if this call connected."""
    ray = import_ray()
    if address:
        _probe(address)
    if ray.is_initialized():
        return False
    os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")
    quiet: dict[str, Any] = {"logging_level": logging.WARNING, "log_to_driver": False}
    try:
        if address:
            ray.init(address=address, **quiet)
        else:
            ray.init(
                num_cpus=workers or os.cpu_count() or 1,
                include_dashboard=False,
                _node_ip_address="127.0.0.1",  # a run of this machine's own stays on it
                **quiet,
            )
    except Exception as e:  # ConnectionError, RuntimeError, grpc errors: all mean "not there"
        where = f"the Ray cluster at {address!r}" if address else "a local Ray"
        raise ExecutorError(f"cannot start or reach {where}: {type(e).__name__}: {e}") from e
    return True


def _probe(address: str) -> None:
    """Fail at once if nothing listens at `address` (ray.init would retry for minutes)."""
    if address == "auto":  # a cluster this machine is a node of: ray.init says if there is none
        return
    client = address.startswith("ray://")
    host, _, port = address.removeprefix("ray://").rpartition(":")
    if not host:
        host, port = port, ""
    try:
        socket.create_connection((host, int(port or (10001 if client else 6379))), PROBE_S).close()
    except (OSError, ValueError) as e:
        raise ExecutorError(f"cannot reach the Ray cluster at {address!r}: {e}") from e


@contextmanager
def ray_session(address: str | None, workers: int | None) -> Iterator[None]:
    """Ray for the length of a command: executors made inside reuse it; a local Ray is shut
    down at the end, a connection to a cluster only closed."""
    started = start_ray(address, workers)
    try:
        yield
    finally:
        if started:
            import_ray().shutdown()


_INLINE_TYPES = (int, float, str, bytes, bool, type(None))


class RayExecutor:
    """Runs each submitted call as a Ray task; `workers` None = the cluster's CPUs.

    An argument object passed to many tasks (a generation's scene spec and sampling region) is
    put into Ray's object store once, on first use, and later tasks get its reference, instead
    of serialising it again for each task; the STORED_ARGS most recently used are kept, so
    one-off arguments do not pile up. Ray hands the task the value either way. An argument must
    not be changed between the submits that share it.
    """

    def __init__(self, address: str | None, workers: int | None) -> None:
        self._ray = import_ray()
        self._owns_ray = start_ray(address, workers)
        cluster_cpus = int(self._ray.cluster_resources().get("CPU", 1))
        self._workers = max(1, workers or cluster_cpus)
        self._remotes: dict[Callable[..., Any], Any] = {}
        self._refs: list[Any] = []
        # id(arg) -> (arg, its ObjectRef), the most recently used STORED_ARGS of them
        self._stored: OrderedDict[int, tuple[object, Any]] = OrderedDict()

    samples_per_task = SAMPLES_PER_TASK

    @property
    def workers(self) -> int:
        return self._workers

    def submit(self, fn: Callable[..., Any], /, *args: object) -> Future[Any]:
        remote = self._remotes.get(fn)
        if remote is None:
            remote = self._ray.remote(max_retries=MAX_RETRIES, retry_exceptions=False)(fn)
            self._remotes[fn] = remote
        ref = remote.remote(*(self._by_reference(arg) for arg in args))
        self._refs.append(ref)
        future: Future[Any] = ref.future()
        return future

    def _by_reference(self, arg: object) -> object:
        if isinstance(arg, _INLINE_TYPES):
            return arg
        stored = self._stored.get(id(arg))
        if stored is None or stored[0] is not arg:
            stored = (arg, self._ray.put(arg))  # holding `arg` keeps its id from being reused
            self._stored[id(arg)] = stored
            while len(self._stored) > STORED_ARGS:
                self._stored.popitem(last=False)
        self._stored.move_to_end(id(arg))
        return stored[1]

    def shutdown(self, cancel_futures: bool = False) -> None:
        if cancel_futures and self._refs:
            _, pending = self._ray.wait(
                self._refs, num_returns=len(self._refs), timeout=0, fetch_local=False
            )
            for ref in pending:
                self._ray.cancel(ref)
        self._refs.clear()
        self._stored.clear()
        if self._owns_ray:
            self._ray.shutdown()
