"""Runs one AT generation (its preview pass, then the full run) in a child process group.

The child leads its own process group (`process_guard.lead_group_tied_to`): the generation's
forkserver and pool workers join it, and the whole group ends when the server does, however it
ends (SIGKILL included) or when the job is stopped. Progress, the preview set and the result
come back over a pipe; the server keeps only a thread waiting on it.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from multiprocessing.connection import Connection
from typing import Any

from server.core.process_guard import group_members, kill_group, lead_group_tied_to
from server.errors import ServerError
from server.jobs.worker_registry import WorkerRegistry
from sim.affordance_template import ATSet
from sim.errors import SimError
from sim.generation import GenerationConfig, generate
from sim.scene_spec import SceneSpec

logger = logging.getLogger(__name__)

GENERATION_NICE = 10  # below the server and the upload parsers on a busy machine
STOP_GRACE_S = 3.0
POLL_S = 0.2
ProgressCallback = Callable[[int, int, int], None]
PreviewCallback = Callable[[ATSet], None]


class GenerationProcessError(ServerError, RuntimeError):
    """The generation failed in its process (the message names the error) or the process died."""


class GenerationStoppedError(ServerError):
    """The run was abandoned because the server is stopping."""


@dataclass(frozen=True)
class GenerationRequest:
    """What the child runs: the scene, the config and the trials of a first preview pass
    (0 = none; only when fewer than the full run); with `preview_only` the preview pass alone
    (its set is the result), as the preview lane runs it (server/jobs/preview_lane.py)."""

    spec: SceneSpec
    config: GenerationConfig
    preview_trials: int = 0
    preview_only: bool = False


def run_generation(
    request: GenerationRequest,
    registry: WorkerRegistry,
    stopping: threading.Event,
    on_progress: ProgressCallback,
    on_preview: PreviewCallback,
) -> ATSet:
    """Run `request` in a child process group and return its set.

    Calls `on_progress(done, total, caging)` and `on_preview(at_set)` from this thread as the
    child reports them. Raises GenerationStoppedError once `stopping` is set (the group is ended),
    GenerationProcessError if the generation raised or its process died.
    """
    context = multiprocessing.get_context("spawn")
    receiver, sender = context.Pipe(duplex=False)
    process = context.Process(
        target=_child_main,
        args=(sender, os.getpid(), request),
        name="atconsole-generation",
        daemon=False,
    )
    process.start()
    sender.close()
    registry.add(process.pid, "generation")
    try:
        return _receive(process, receiver, stopping, on_progress, on_preview)
    finally:
        receiver.close()
        _end(process)
        registry.remove(process.pid)


def _receive(
    process: multiprocessing.process.BaseProcess,
    receiver: Connection,
    stopping: threading.Event,
    on_progress: ProgressCallback,
    on_preview: PreviewCallback,
) -> ATSet:
    while True:
        if stopping.is_set():
            raise GenerationStoppedError("stopped: the server shut down during generation")
        if not receiver.poll(POLL_S):
            continue
        try:
            kind, *payload = receiver.recv()
        except (EOFError, OSError) as e:
            process.join(5.0)
            raise GenerationProcessError(
                f"the generation process ended without a result ({_exit_text(process.exitcode)})"
            ) from e
        if kind == "progress":
            on_progress(*payload)
        elif kind == "preview":
            on_preview(payload[0])
        elif kind == "done":
            return payload[0]
        else:
            raise GenerationProcessError(payload[0])


def _end(process: multiprocessing.process.BaseProcess) -> None:
    """Let a finished child exit; end a running one and its whole group."""
    process.join(STOP_GRACE_S if process.exitcode is None else 0)
    if process.exitcode is None and process.pid is not None:
        try:
            os.kill(process.pid, signal.SIGTERM)  # it ends its group, sparing the tracker
        except ProcessLookupError:
            pass
        process.join(STOP_GRACE_S)
    if process.pid is None:
        return
    deadline = time.monotonic() + STOP_GRACE_S
    while group_members(process.pid) and time.monotonic() < deadline:
        time.sleep(0.05)  # a forkserver or resource tracker exits once the leader has gone
    kill_group(process.pid)  # whatever is left of the group
    process.join(1.0)


def _exit_text(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit code {code}"


def _resource_tracker_pid() -> list[int]:
    from multiprocessing import resource_tracker

    pid = getattr(getattr(resource_tracker, "_resource_tracker", None), "_pid", None)
    return [pid] if isinstance(pid, int) else []


# The preview validates a few candidates only: its point is to show held grasps within seconds.
PREVIEW_CANDIDATES = 12


def _child_main(sender: Connection, parent_pid: int, request: GenerationRequest) -> None:
    lead_group_tied_to(parent_pid, spare=_resource_tracker_pid)
    try:
        os.nice(GENERATION_NICE)
    except OSError:
        pass
    from sim.executors import executor_session

    def send(*message: Any) -> None:
        sender.send(message)

    config = request.config
    try:
        with executor_session(config.executor, config.workers):
            _generate_both(request, send)
    except SimError as e:  # the generation's own refusal: its message says what was wrong
        send("error", str(e))
    except Exception as e:  # reported to the job; the child has nothing else to do with it
        send("error", f"{type(e).__name__}: {e}")
    finally:
        sender.close()


def preview_config(config: GenerationConfig, preview_trials: int) -> GenerationConfig:
    """The preview pass of a run: `preview_trials` trials, at most PREVIEW_CANDIDATES
    validated, without the offered ATs' margin and perturbed runs (the full run measures them)."""
    return replace(
        config,
        trials=preview_trials,
        candidates=min(config.candidates, PREVIEW_CANDIDATES),
        characterize=False,
    )


def _generate_both(request: GenerationRequest, send: Callable[..., None]) -> None:
    """The preview pass (if any), then the full run (unless `preview_only`: then the preview's
    set is the result); their sets and progress go to `send`."""
    config = request.config
    if 0 < request.preview_trials < config.trials:
        last_sent: tuple[str, ...] = ()

        def show(at_set: ATSet) -> None:  # the preview as its grasps are validated
            nonlocal last_sent
            ids = tuple(t.id for t in at_set.templates)
            if ids and ids != last_sent:
                last_sent = ids
                send("preview", at_set)

        preview = generate(
            request.spec, preview_config(config, request.preview_trials), partial=show
        )
        if request.preview_only:
            send("done", preview)
            return
        show(preview)
    elif request.preview_only:
        raise ValueError("a preview-only request needs 0 < preview_trials < trials")
    started = time.perf_counter()
    at_set = generate(request.spec, config, lambda *p: send("progress", *p))
    logger.debug("generation ran %.1f s", time.perf_counter() - started)
    send("done", at_set)


__all__ = [
    "GenerationProcessError",
    "GenerationRequest",
    "GenerationStoppedError",
    "run_generation",
]
