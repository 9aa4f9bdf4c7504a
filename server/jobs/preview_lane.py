"""The preview lane: each job's quick first pass runs on a thread of its own, at once, however
many full runs are queued or running, so an upload's first ATs never wait behind another
component's job.

A job's full run starts once its preview has ended (the preview comes first); a preview still
running when its job ends (or when the server stops) is stopped, and a preview never reaches the
consoles after its job's set is stored.
"""

from __future__ import annotations

import logging
import queue
import threading
from collections.abc import Callable
from dataclasses import dataclass

from server.jobs.generation_process import GenerationRequest, GenerationStoppedError, run_generation
from server.jobs.worker_registry import WorkerRegistry
from sim.affordance_template import ATSet

logger = logging.getLogger(__name__)

PreviewSink = Callable[[ATSet], None]
RequestFactory = Callable[[], GenerationRequest]


@dataclass
class _Preview:
    job_id: int
    request: RequestFactory  # builds the preview's request (reads the store) on the lane
    sink: PreviewSink
    started: Callable[[], None]  # the preview begins: its job is running
    done: threading.Event
    stop: threading.Event


class PreviewLane:
    """Runs previews one at a time, in submission order, on a thread of its own."""

    def __init__(self, registry: WorkerRegistry, stopping: threading.Event) -> None:
        self._registry, self._stopping = registry, stopping
        self._queue: queue.Queue[_Preview | None] = queue.Queue()
        self._previews: dict[int, _Preview] = {}
        self._lock = threading.Lock()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(
                target=self._loop, name="atconsole-previews", daemon=True
            )
            self._thread.start()

    def stop(self, timeout: float) -> None:
        """End the running preview and drop the queued ones (their jobs are the runner's)."""
        with self._lock:
            for preview in self._previews.values():
                preview.stop.set()
                preview.done.set()
        self._queue.put(None)
        if self._thread is not None:
            self._thread.join(timeout)

    def submit(
        self,
        job_id: int,
        request: RequestFactory,
        sink: PreviewSink,
        started: Callable[[], None],
    ) -> None:
        """Queue job `job_id`'s preview; `started()` is called when it begins, `sink` gets its
        sets while its job is still open."""
        preview = _Preview(job_id, request, sink, started, threading.Event(), threading.Event())
        with self._lock:
            self._previews[job_id] = preview
        self._queue.put(preview)

    def wait(self, job_id: int) -> None:
        """Block until job `job_id`'s preview (if it has one) has ended or the server stops."""
        with self._lock:
            preview = self._previews.get(job_id)
        if preview is None:
            return
        while not preview.done.wait(0.2):
            if self._stopping.is_set():
                return

    def close(self, job_id: int) -> None:
        """Job `job_id` has ended: its preview stops and sends nothing more."""
        with self._lock:
            preview = self._previews.pop(job_id, None)
        if preview is not None:
            preview.stop.set()

    def _loop(self) -> None:
        while not self._stopping.is_set():
            preview = self._queue.get()
            if preview is None:
                return
            try:
                if not preview.stop.is_set():
                    self._run(preview)
            except GenerationStoppedError:
                pass
            except Exception:  # a preview only: the job's full run still reports
                logger.exception("preview of generation job %d failed", preview.job_id)
            finally:
                preview.done.set()

    def _run(self, preview: _Preview) -> None:
        either = _Either(self._stopping, preview.stop)
        last: tuple[str, ...] = ()

        def send(at_set: ATSet) -> None:
            nonlocal last
            ids = tuple(t.id for t in at_set.templates)
            with self._lock:
                open_job = preview.job_id in self._previews and not preview.stop.is_set()
                if open_job and ids and ids != last:
                    last = ids
                    preview.sink(at_set)

        request = preview.request()
        preview.started()
        final = run_generation(request, self._registry, either, _ignore, send)
        send(final)


def _ignore(*_: int) -> None:
    """Progress of a preview is not reported (the job's full run reports its own)."""


class _Either(threading.Event):
    """Set when either of two events is (run_generation polls `is_set`)."""

    def __init__(self, first: threading.Event, second: threading.Event) -> None:
        super().__init__()
        self._first, self._second = first, second

    def is_set(self) -> bool:
        return self._first.is_set() or self._second.is_set()
