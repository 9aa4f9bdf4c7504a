"""Background AT generation: one job at a time on a thread, progress in the store and as events."""

from __future__ import annotations

import logging
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from server.settings import Settings
from server.storage import ComponentRecord, JobRecord, Store
from server.storage.store import ACTIVE_STATUSES
from sim.generation import GenerationConfig, SceneSpec, default_hand_urdf, generate
from sim.physics_scene import BoxObstacle, MeshBody

logger = logging.getLogger(__name__)

EventCallback = Callable[[dict[str, Any]], None]
SHIPPED_APPLIANCE = ("appliances", "microwave", "microwave.yaml")


class GenerationJobError(RuntimeError):
    """A generation job cannot run (its component's data is missing or unusable)."""


class _Stopped(Exception):
    """Raised from the progress callback to abandon a run when the runner stops."""


@dataclass(frozen=True)
class _Request:
    job_id: int
    seed: int
    trials: int


def _mesh_body(store: Store, component: ComponentRecord, world_T_body: np.ndarray) -> MeshBody:
    from sim.component_mesh import load_component_mesh

    path = store.mesh_path(component)
    if not path.is_file():
        raise GenerationJobError(
            f"mesh file {component.mesh_file} of component {component.name!r} "
            f"(id {component.id}) is missing from the data dir {store.data_dir}"
        )
    mesh = load_component_mesh(path, component.mesh_units)
    return MeshBody(np.asarray(mesh.vertices), np.asarray(mesh.faces), world_T_body)


def scene_spec_for_component(store: Store, component_id: int) -> SceneSpec:
    """The generation scene of a stored component.

    In an appliance (world = appliance frame): the housing panels and the appliance's other
    components are the environment; a component with the same name is left out (an upload of
    that name replaces it). Free-standing (world = object frame): no environment.
    """
    component = store.get_component(component_id)
    if component.appliance_id is None:
        return SceneSpec(
            component=component.name,
            appliance=None,
            target=_mesh_body(store, component, np.eye(4)),
            com_object=component.com_object,
            hand_urdf=default_hand_urdf(),
            mass=component.mass,
            extraction_direction=_unit(component.extraction_direction),
        )
    appliance = store.get_appliance(component.appliance_id)
    others = [
        c
        for c in store.list_components(appliance.id)
        if c.id != component.id and c.name != component.name
    ]
    return SceneSpec(
        component=component.name,
        appliance=appliance.name,
        target=_mesh_body(store, component, component.appliance_T_object),
        com_object=component.com_object,
        boxes=tuple(BoxObstacle(p.size, p.appliance_T_panel) for p in appliance.panels),
        obstacles=tuple(_mesh_body(store, c, c.appliance_T_object) for c in others),
        hand_urdf=default_hand_urdf(),
        mass=component.mass,
        extraction_direction=_unit(component.extraction_direction),
    )


def _unit(vector: np.ndarray) -> tuple[float, float, float]:
    v = np.asarray(vector, dtype=np.float64)
    return tuple(float(x) for x in v / np.linalg.norm(v))  # type: ignore[return-value]


def job_event(job: JobRecord) -> dict[str, Any]:
    return {
        "type": "job",
        "job_id": job.id,
        "component_id": job.component_id,
        "status": job.status,
        "trials_done": job.trials_done,
        "trials_total": job.trials_total,
        "caging": job.caging_so_far,
        "message": job.message,
    }


class JobRunner:
    """Runs generation jobs one at a time on a background thread.

    Constructing it marks jobs a previous process left queued or running as failed (one runner
    per database). `on_event(dict)` is called from the job thread (and from `submit`'s caller)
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
    ) -> None:
        self.store, self.settings = store, settings
        self._on_event = on_event
        self._interval = progress_interval_s
        self._queue: queue.Queue[_Request | None] = queue.Queue()
        self._stopping = threading.Event()
        self._idle = threading.Condition()
        self._unfinished = 0
        self._thread: threading.Thread | None = None
        store.mark_interrupted_jobs_failed()

    # --- control -----------------------------------------------------------------------------
    def start(self) -> None:
        if self._thread is not None:
            return
        self._thread = threading.Thread(target=self._loop, name="atconsole-jobs", daemon=True)
        self._thread.start()
        logger.info("generation job runner started")

    def stop(self, timeout: float = 30.0) -> None:
        """Stop after abandoning the running job at its next progress step (it is marked
        failed); jobs still queued are marked failed. Waits up to `timeout` s for the thread."""
        self._stopping.set()
        self._queue.put(None)
        if self._thread is not None:
            self._thread.join(timeout)
            if self._thread.is_alive():
                logger.warning("generation job thread did not stop within %.0f s", timeout)
        self._drain("stopped: the server shut down before the job ran")
        logger.info("generation job runner stopped")

    def submit(self, component_id: int, *, seed: int = 0, trials: int | None = None) -> JobRecord:
        """Queue a generation job for a stored component (NotFoundError if there is none)."""
        trials = trials or self.settings.generation_trials
        job = self.store.create_job(component_id, trials)
        with self._idle:
            self._unfinished += 1
        self._queue.put(_Request(job.id, seed, trials))
        self._emit(job_event(job))
        logger.info("queued generation job %d for component %d", job.id, component_id)
        return job

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until every submitted job has finished; False on timeout."""
        with self._idle:
            return self._idle.wait_for(lambda: self._unfinished == 0, timeout)

    def ensure_initial_data(self) -> list[JobRecord]:
        """Register the shipped microwave on a fresh data dir and queue generation for every
        shipped component that has no AT set and no job queued or running. Returns the jobs."""
        from assets import asset_path

        if not self.store.list_appliances():
            self.store.add_appliance_from_file(asset_path(*SHIPPED_APPLIANCE))
        active = {j.component_id for j in self.store.list_jobs(statuses=ACTIVE_STATUSES)}
        return [
            self.submit(c.id)
            for c in self.store.list_components()
            if c.source == "shipped" and c.id not in active and not self.store.has_at_set(c.id)
        ]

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
        job = self.store.start_job(request.job_id)
        self._emit(job_event(job))
        progress = _Progress(self, job.id)
        try:
            spec = scene_spec_for_component(self.store, job.component_id)
            config = GenerationConfig(
                trials=request.trials,
                keep=self.settings.generation_keep,
                seed=request.seed,
                workers=self.settings.generation_workers,
            )
            self._preview(job, spec, config)
            at_set = generate(spec, config, progress)
            progress.flush()
            record = self.store.save_at_set(job.component_id, job.id, at_set)
        except _Stopped:
            failed = self.store.fail_job(job.id, "stopped: the server shut down during generation")
            self._emit(job_event(failed))
            return
        except Exception as e:
            logger.exception("generation job %d failed", job.id)
            self._emit(job_event(self.store.fail_job(job.id, f"{type(e).__name__}: {e}")))
            return
        stats = at_set.stats
        done = self.store.finish_job(
            job.id,
            f"{len(at_set.templates)} ATs from {stats.caging_trials} caging of "
            f"{stats.trials_run} trials in {stats.wall_time_s:.1f} s; {stats.validation.verdict}",
        )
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

    def _preview(self, job: JobRecord, spec: SceneSpec, config: GenerationConfig) -> None:
        """A quick first pass (`generation_preview_trials`) sent to the consoles at once, so the
        operator sees ATs within seconds. It is not stored: the job's one stored set is the full
        one, saved when the job ends (a failed job leaves none)."""
        trials = self.settings.generation_preview_trials
        if not 0 < trials < config.trials:
            return
        preview = generate(spec, replace(config, trials=trials), self._check_stopping)
        if preview.templates:
            self._emit(
                {
                    "type": "preview",
                    "component_id": job.component_id,
                    "job_id": job.id,
                    "at_set": preview,
                }
            )

    def _check_stopping(self, *_: int) -> None:
        """A progress callback that only lets a stop interrupt the run."""
        if self._stopping.is_set():
            raise _Stopped

    def _emit(self, event: dict[str, Any]) -> None:
        if self._on_event is None:
            return
        try:
            self._on_event(event)
        except Exception:
            logger.exception("event listener failed on %s", event.get("type"))


class _Progress:
    """The progress callback of one run: writes the job row and emits an event at most every
    `interval` s (and at once when the first caging trial appears)."""

    def __init__(self, runner: JobRunner, job_id: int) -> None:
        self.runner, self.job_id = runner, job_id
        self.last_write = -np.inf
        self.latest: tuple[int, int, int] | None = None
        self.written: tuple[int, int, int] | None = None

    def __call__(self, done: int, total: int, caging: int) -> None:
        if self.runner._stopping.is_set():
            raise _Stopped
        first_caging = caging > 0 and (self.written is None or self.written[2] == 0)
        self.latest = (done, total, caging)
        if first_caging or time.monotonic() - self.last_write >= self.runner._interval:
            self.flush()

    def flush(self) -> None:
        if self.latest is None or self.latest == self.written:
            return
        job = self.runner.store.update_job_progress(self.job_id, *self.latest)
        self.written, self.last_write = self.latest, time.monotonic()
        self.runner._emit(job_event(job))


__all__ = ["GenerationJobError", "JobRunner", "job_event", "scene_spec_for_component"]
