"""Background AT generation: one job at a time, each in its own process group (see
server/jobs/generation_process.py), progress in the store and as events."""

from __future__ import annotations

import logging
import queue
import socket
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server.core.settings import Settings
from server.errors import ServerError
from server.jobs.generation_process import GenerationRequest, GenerationStoppedError, run_generation
from server.jobs.generation_scene import GenerationJobError, scene_spec_for_component
from server.jobs.preview_lane import PreviewLane
from server.jobs.progress import JobProgress, job_event
from server.jobs.report import clearance_clause, job_summary, part_clearance
from server.jobs.shipped_sets import SHIPPED_APPLIANCE, matching_shipped_set
from server.jobs.worker_registry import WorkerRegistry
from server.storage import JobRecord, StorageError, Store
from server.storage.job_queries import ACTIVE_STATUSES
from sim.affordance_template import ATSet
from sim.generation import GenerationConfig
from sim.scene_spec import SceneSpec
from sim.wrist import WristCylinder

logger = logging.getLogger(__name__)

EventCallback = Callable[[dict[str, Any]], None]
_STOPPED_BEFORE = "stopped: the server shut down before the job ran"
_STOPPED_DURING = "stopped: the server shut down during generation"
HEARTBEAT_S = 10.0  # how often a runner refreshes its jobs' heartbeat in the database
STALE_AFTER_S = 60.0  # another console's job whose heartbeat is older than this is failed


def job_owner(data_dir: Path) -> str:
    """The identity of a console in the jobs it queues: this machine and its data dir. One
    console runs per data dir (its worker registry is there), so a job of this owner found
    queued or running at start was left by this console's previous run."""
    return f"{socket.gethostname()}:{Path(data_dir).resolve()}"


@dataclass(frozen=True)
class _Request:
    job_id: int
    seed: int
    trials: int


class JobRunner:
    """Runs generation jobs one at a time on a background thread.

    Several consoles may share one database: each runs only the jobs it queued (`job_owner`),
    claimed atomically, and refreshes their heartbeat every `heartbeat_s` on a thread of its own.
    Constructing it marks as failed the jobs this console's previous run left queued or running,
    and those of any console whose heartbeat is older than `stale_after_s` (checked again at
    every heartbeat), and ends the worker processes a killed server left behind (recorded in the
    data dir). `on_event(dict)` is called from the job thread (and from `submit`'s caller)
    with {"type": "job", ...} on every status change and throttled progress, and
    {"type": "ats", "component_id", "at_set_id", "job_id", "count"} when a set is saved;
    a server marshals it to its event loop itself.
    """

    def __init__(
        self,
        store: Store,
        settings: Settings,
        on_event: EventCallback | None = None,
        progress_interval_s: float = 0.25,
        wrist: tuple[WristCylinder, ...] = (),
        heartbeat_s: float = HEARTBEAT_S,
        stale_after_s: float = STALE_AFTER_S,
    ) -> None:
        """`wrist`: the wrist behind the hand that generation checks (sim/wrist.py; () = the
        default mounting's flange)."""
        self.store, self.settings = store, settings
        self.wrist = wrist
        self._on_event = on_event
        self._interval = progress_interval_s
        self._queue: queue.Queue[_Request | None] = queue.Queue()
        self._stopping = threading.Event()
        self._idle = threading.Condition()
        self._unfinished = 0
        self._thread: threading.Thread | None = None
        self._heartbeat_thread: threading.Thread | None = None
        self.heartbeat_s, self.stale_after_s = heartbeat_s, stale_after_s
        self.owner = job_owner(settings.data_dir)
        self.workers = WorkerRegistry(settings.data_dir)
        self.workers.sweep()
        store.mark_interrupted_jobs_failed(owner=self.owner, stale_after_s=stale_after_s)
        self._previews = PreviewLane(self.workers, self._stopping)

    # --- control -----------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._loop, name="atconsole-jobs", daemon=True)
        self._thread.start()
        self._previews.start()
        self._heartbeat_thread = threading.Thread(
            target=self._heartbeat, name="atconsole-job-heartbeat", daemon=True
        )
        self._heartbeat_thread.start()
        logger.info("generation job runner started")

    def stop(self, timeout: float = 30.0) -> None:
        """Stop after ending the running job's processes (it is marked failed); jobs still
        queued are marked failed. Waits up to `timeout` s for the thread."""
        self._stopping.set()
        self._queue.put(None)
        self._previews.stop(timeout)
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                logger.warning("generation job thread did not stop within %.0f s", timeout)
        if self._heartbeat_thread is not None:
            self._heartbeat_thread.join(timeout)
        self._drain(_STOPPED_BEFORE)
        logger.info("generation job runner stopped")

    def submit(self, component_id: int, *, seed: int = 0, trials: int | None = None) -> JobRecord:
        """Queue a generation job for a stored component (NotFoundError if there is none)."""
        trials = trials or self.settings.generation_trials
        job = self.store.create_job(component_id, trials, owner=self.owner)
        with self._idle:
            self._unfinished += 1
        request = _Request(job.id, seed, trials)
        preview_trials = self.settings.generation_preview_trials
        if 0 < preview_trials < trials:  # on its own lane: never behind another job

            def preview_request() -> GenerationRequest:
                spec = scene_spec_for_component(self.store, component_id, self.wrist)
                return GenerationRequest(spec, self._config(request), preview_trials, True)

            self._previews.submit(
                job.id,
                preview_request,
                lambda preview: self._emit_preview(job, preview),
                lambda: self._start(job.id),
            )
        self._queue.put(request)
        self._emit(job_event(job))
        logger.info("queued generation job %d for component %d", job.id, component_id)
        return job

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until every submitted job has finished; False on timeout."""
        with self._idle:
            return self._idle.wait_for(lambda: self._unfinished == 0, timeout)

    def ensure_initial_data(self) -> list[JobRecord]:
        """Register the shipped microwave on a fresh data dir and give every shipped component
        that has no AT set and no job queued or running its shipped set
        (server/jobs/shipped_sets.py) if that was generated from the inputs this runner would
        generate from, else queue its generation. Returns the jobs queued."""
        from assets import asset_path

        if not self.store.list_appliances():
            try:
                self.store.add_appliance_from_file(asset_path(*SHIPPED_APPLIANCE))
            except StorageError:  # another console on this database registered it meanwhile
                if not self.store.list_appliances():
                    raise
        active = {j.component_id for j in self.store.list_jobs(statuses=ACTIVE_STATUSES)}
        jobs = []
        for c in self.store.list_components():
            if c.source != "shipped" or c.id in active or self.store.has_at_set(c.id):
                continue
            spec = scene_spec_for_component(self.store, c.id, self.wrist)
            shipped = matching_shipped_set(spec, self._config(_Request(0, 0, 0)))
            if shipped is None:
                jobs.append(self.submit(c.id))
                continue
            record = self.store.save_at_set(c.id, None, shipped)
            logger.info("component %s: the shipped set (%d ATs)", c.name, len(record.at_ids))
            self._emit(
                {
                    "type": "ats",
                    "component_id": c.id,
                    "at_set_id": record.id,
                    "job_id": None,
                    "count": len(record.at_ids),
                }
            )
        return jobs

    def _config(self, request: _Request) -> GenerationConfig:
        """The run of `request` (trials 0 = the settings' own)."""
        return GenerationConfig(
            trials=request.trials or self.settings.generation_trials,
            keep=self.settings.generation_keep,
            candidates=self.settings.generation_candidates,
            seed=request.seed,
            workers=self.settings.generation_workers,
            executor=self.settings.generation_executor_config,
        )

    # --- the heartbeat thread ----------------------------------------------------------------
    def _heartbeat(self) -> None:
        """Say this console still runs its jobs; fail those of consoles that stopped saying so.
        A database that is down is logged and tried again at the next beat."""
        while not self._stopping.wait(self.heartbeat_s):
            try:
                self.store.heartbeat_jobs(self.owner)
                failed = self.store.mark_interrupted_jobs_failed(
                    "interrupted: its console stopped refreshing it (crashed or cut off)",
                    stale_after_s=self.stale_after_s,
                )
                for job_id in failed:
                    self._emit(job_event(self.store.get_job(job_id)))
            except Exception:
                logger.exception("generation job heartbeat failed (will try again)")

    # --- the job thread ----------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._stopping.is_set():
            request = self._queue.get()
            if request is None:
                break
            try:
                self._run(request)
            except Exception:  # the store itself failed; keep serving the other jobs
                logger.exception("generation job %d could not be recorded", request.job_id)
            finally:
                self._done_one()

    def _done_one(self) -> None:
        with self._idle:
            self._unfinished -= 1
            self._idle.notify_all()

    def _drain(self, message: str) -> None:
        while True:
            try:
                request = self._queue.get_nowait()
            except queue.Empty:
                return
            if request is not None:
                self._emit(job_event(self.store.fail_job(request.job_id, message)))
                self._done_one()

    def _run(self, request: _Request) -> None:
        self._previews.wait(request.job_id)  # the job's preview comes first
        try:
            self._run_full(request)
        finally:
            self._previews.close(request.job_id)

    def _start(self, job_id: int) -> JobRecord | None:
        """The job begins (its preview or, without one, its full run): it is claimed, atomically,
        unless its preview already did; None when it is no longer queued (failed meanwhile, e.g.
        as stale by another console): it is then not run twice."""
        job = self.store.get_job(job_id)
        if job.status == "running" and job.owner == self.owner:
            return job
        claimed = self.store.claim_job(job_id, self.owner)
        if claimed is None:
            logger.warning("generation job %d is no longer queued; not run", job_id)
            return None
        self._emit(job_event(claimed))
        return claimed

    def _run_full(self, request: _Request) -> None:
        if self._stopping.is_set():
            began = self.store.get_job(request.job_id).status == "running"
            message = _STOPPED_DURING if began else _STOPPED_BEFORE
            self._emit(job_event(self.store.fail_job(request.job_id, message)))
            return
        job = self._start(request.job_id)
        if job is None:
            return
        progress = JobProgress(self.store, self._emit, self._interval, job.id)
        spec: SceneSpec | None = None
        try:
            spec = scene_spec_for_component(self.store, job.component_id, self.wrist)
            generation = GenerationRequest(spec, self._config(request))  # preview: its lane
            at_set = run_generation(
                generation,
                self.workers,
                self._stopping,
                progress,
                lambda preview: self._emit_preview(job, preview),
            )
            progress.flush()
            record = self.store.save_at_set(job.component_id, job.id, at_set)
        except GenerationStoppedError as e:
            self._emit(job_event(self.store.fail_job(job.id, str(e))))
            return
        except Exception as e:
            logger.exception("generation job %d failed", job.id)
            message = str(e) if isinstance(e, ServerError) else f"{type(e).__name__}: {e}"
            self._emit(job_event(self.store.fail_job(job.id, message + self._hint(spec))))
            return
        clearance = part_clearance(spec) if not at_set.templates else None
        if at_set.templates:
            self.store.note_ats_shown(job.id)
        done = self.store.finish_job(job.id, job_summary(at_set, clearance))
        self._emit(
            {
                "type": "ats",
                "component_id": job.component_id,
                "at_set_id": record.id,
                "job_id": job.id,
                "count": len(record.at_ids),
            }
        )
        self._emit(job_event(done))
        logger.info("generation job %d done: %s", job.id, done.message)

    @staticmethod
    def _hint(spec: SceneSpec | None) -> str:
        """The clearance clause for a failed run's message (empty when the part has room)."""
        if spec is None:
            return ""
        try:
            return clearance_clause(part_clearance(spec))
        except Exception:  # a hint only: the failure itself is already reported
            logger.exception("clearance of the failed job's part could not be computed")
            return ""

    def _emit_preview(self, job: JobRecord, preview: ATSet) -> None:
        """A quick first pass (`generation_preview_trials`) sent to the consoles at once, so the
        operator sees ATs within seconds. It is not stored: the job's one stored set is the full
        one, saved when the job ends (a failed job leaves none)."""
        if preview.templates:
            self.store.note_ats_shown(job.id)
        self._emit(
            {
                "type": "preview",
                "component_id": job.component_id,
                "job_id": job.id,
                "at_set": preview,
            }
        )

    def _emit(self, event: dict[str, Any]) -> None:
        if self._on_event is None:
            return
        try:
            self._on_event(event)
        except Exception:
            logger.exception("event listener failed on %s", event.get("type"))


__all__ = ["GenerationJobError", "JobRunner", "job_event", "scene_spec_for_component"]
