"""Where generation's tasks run: inline (one worker), a local process pool (the default) or Ray
(sim/ray_executor.py). Every executor hands back concurrent.futures Futures, and generation
merges their results in submission order, so the AT set does not depend on the executor."""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any, Literal, Protocol

ExecutorKind = Literal["process", "ray"]
EXECUTOR_KINDS: tuple[ExecutorKind, ...] = ("process", "ray")


@dataclass(frozen=True)
class ExecutorConfig:
    """`kind` process = a pool on this machine; ray = Ray tasks, on the cluster at `address`
    (e.g. `auto`, `ray://head:10001`) or, without one, on a local Ray started for the run."""

    kind: ExecutorKind = "process"
    address: str | None = None


# Grasp-trial samples per task on this machine's executors: a chunk of 16 costs a worker about
# 0.15 s, little next to a process pool's hand-over and small enough that the samples run past
# the trials wanted (whose results are dropped) stay few.
SAMPLES_PER_TASK = 16


class Executor(Protocol):
    """Runs tasks (`submit`) on `workers` parallel workers; `samples_per_task` is the size of
    the grasp-trial chunks that suits it (the AT set does not depend on it)."""

    @property
    def workers(self) -> int: ...

    @property
    def samples_per_task(self) -> int: ...

    def submit(self, fn: Callable[..., Any], /, *args: object) -> Future[Any]: ...

    def shutdown(self, *, cancel_futures: bool = False) -> None: ...


class InlineExecutor:
    """Runs tasks in the calling process (one worker): same code path, no pickling."""

    workers = 1
    samples_per_task = SAMPLES_PER_TASK

    def submit(self, fn: Callable[..., Any], /, *args: object) -> Future[Any]:
        future: Future[Any] = Future()
        future.set_result(fn(*args))
        return future

    def shutdown(self, cancel_futures: bool = False) -> None:
        return None


class ProcessExecutor(ProcessPoolExecutor):
    """A forkserver pool of `workers` processes that preload the generation modules."""

    def __init__(self, workers: int) -> None:
        context = multiprocessing.get_context("forkserver")
        context.set_forkserver_preload(["sim.generation"])
        super().__init__(max_workers=workers, mp_context=context)
        self._workers = workers

    samples_per_task = SAMPLES_PER_TASK

    @property
    def workers(self) -> int:
        return self._workers


def make_executor(config: ExecutorConfig, workers: int | None) -> Executor:
    """The executor `config` names; `workers` None = all cores (of the Ray cluster for ray)."""
    if config.kind == "ray":
        from sim.ray_executor import RayExecutor

        return RayExecutor(config.address, workers)
    count = workers or os.cpu_count() or 1
    return InlineExecutor() if count <= 1 else ProcessExecutor(count)


@contextmanager
def executor_session(config: ExecutorConfig, workers: int | None) -> Iterator[None]:
    """What the executor needs for the length of a command: for ray, one Ray connection (or local
    Ray) that every generation inside reuses; nothing for the process pool."""
    if config.kind != "ray":
        yield
        return
    from sim.ray_executor import ray_session

    with ray_session(config.address, workers):
        yield
