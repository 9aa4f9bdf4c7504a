"""Background generation jobs: scene building from the store, progress, results, failures, stop."""

from __future__ import annotations

import threading
import time
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest
import trimesh

from assets import asset_path
from server.core.settings import Settings
from server.jobs import runner as runner_module
from server.jobs.generation_scene import GenerationJobError, scene_spec_for_component
from server.jobs.runner import JobRunner
from server.storage import NotFoundError, Store
from sim import appliance
from sim.scene_spec import appliance_scene_specs
from tests.server.conftest import JOB_TIMEOUT_S
from tests.support.store_samples import component_id, sample_at_set

MICROWAVE = asset_path("appliances", "microwave", "microwave.yaml")
pytestmark = pytest.mark.both_backends


class Events:
    """Thread-safe event sink for `on_event`."""

    def __init__(self) -> None:
        self.items: list[dict] = []
        self.lock = threading.Lock()

    def __call__(self, event: dict) -> None:
        with self.lock:
            self.items.append(event)

    def of(self, job_id: int) -> list[dict]:
        with self.lock:
            return [e for e in self.items if e.get("job_id") == job_id]


@pytest.fixture
def settings(tmp_path: Path, database_url: str) -> Settings:
    return Settings(
        data_dir=tmp_path,
        database_url=database_url,
        generation_trials=30,
        generation_candidates=6,
        generation_workers=1,
    )


@pytest.fixture
def store(settings: Settings) -> Store:
    s = Store.from_settings(settings)
    yield s
    s.close()


def test_settings_from_the_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ATCONSOLE_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("ATCONSOLE_GENERATION_TRIALS", "30")
    monkeypatch.setenv("ATCONSOLE_GENERATION_WORKERS", "")
    s = Settings()
    assert s.data_dir == tmp_path and s.generation_trials == 30 and s.generation_workers is None
    assert s.database_url == f"sqlite:///{tmp_path / 'atconsole.db'}"
    monkeypatch.setenv("ATCONSOLE_DATABASE_URL", "postgresql+psycopg://u@db/atconsole")
    assert Settings().database_url == "postgresql+psycopg://u@db/atconsole"
    monkeypatch.setenv("ATCONSOLE_PORT", "0")
    with pytest.raises(ValueError, match="port"):
        Settings()


def test_scene_of_a_shipped_component_is_the_appliance_scene(store: Store) -> None:
    store.add_appliance_from_file(MICROWAVE)
    spec = scene_spec_for_component(store, component_id(store, "C"))
    (expected,) = appliance_scene_specs(appliance.load(MICROWAVE), ["C"])
    assert (spec.component, spec.appliance) == ("C", "microwave")
    assert len(spec.boxes) == 17 and len(spec.obstacles) == 2
    assert spec.key == expected.key and spec.mesh_sha256 == expected.mesh_sha256


def test_scene_of_an_uploaded_component(store: Store) -> None:
    microwave = store.add_appliance_from_file(MICROWAVE)
    mesh = MICROWAVE.parent / "component_A.stl"
    free = store.add_uploaded_component("loose", mesh, 0.3)
    spec = scene_spec_for_component(store, free.id)
    assert spec.appliance is None and spec.boxes == () and spec.obstacles == ()
    np.testing.assert_array_equal(spec.target.world_T_body, np.eye(4))
    a = store.get_component(component_id(store, "A"))
    replacement = store.add_uploaded_component(
        "A", mesh, 0.3, com_object=a.com_object, appliance_id=microwave.id,
        appliance_T_object=a.appliance_T_object,
    )  # fmt: skip
    spec = scene_spec_for_component(store, replacement.id)
    assert spec.appliance == "microwave" and len(spec.obstacles) == 2  # B and C, not the old A


# The cube's run: a quarter of its validated grasps hold (squeezed, most turn it more than the
# protocol's 5 degrees), so it takes some twelve candidates to find a few.
CUBE_TRIALS, CUBE_CANDIDATES = 48, 12


def _holdable_cube(store: Store) -> int:
    """A free-standing 5 cm cube of 0.1 kg: a part the hand holds (most of the shipped parts'
    grasps fail validation at the few trials these tests run)."""
    mesh = trimesh.exchange.stl.export_stl(trimesh.creation.box((0.05, 0.05, 0.05)))
    return store.add_uploaded_component("cube", mesh, 0.1).id


def test_generation_job_runs_to_done(settings: Settings, store: Store) -> None:
    store.add_appliance_from_file(MICROWAVE)
    cid = _holdable_cube(store)
    events = Events()
    cube_settings = settings.model_copy(
        update={"generation_trials": CUBE_TRIALS, "generation_candidates": CUBE_CANDIDATES}
    )
    runner = JobRunner(store, cube_settings, events)
    job = runner.submit(cid)
    runner.start()
    assert runner.wait_idle(JOB_TIMEOUT_S)
    runner.stop()
    done = store.get_job(job.id)
    assert done.status == "done", done.message
    assert (done.trials_done, done.trials_total) == (CUBE_TRIALS, CUBE_TRIALS)
    assert done.caging_so_far > 0 and done.first_at_visible_at is not None
    assert done.started_at <= done.first_at_visible_at <= done.finished_at
    statuses = [e["status"] for e in events.of(job.id) if e["type"] == "job"]
    assert statuses[:2] == ["queued", "running"] and statuses[-1] == "done"
    progress = [e["trials_done"] for e in events.of(job.id) if e.get("status") == "running"]
    assert progress == sorted(progress) and progress[-1] == CUBE_TRIALS
    (ats_event,) = [e for e in events.of(job.id) if e["type"] == "ats"]
    at_set = store.latest_at_set(cid)
    assert ats_event["component_id"] == cid and ats_event["count"] == len(at_set.templates) >= 1
    assert at_set.component == "cube" and at_set.parameters["trials"] == CUBE_TRIALS
    assert all(t.caging and t.validation.extracted for t in at_set.templates)
    assert store.latest_at_set_record(cid).job_id == job.id


def test_a_job_whose_set_has_no_ats_never_showed_one(
    settings: Settings, store: Store, monkeypatch: pytest.MonkeyPatch
) -> None:
    store.add_appliance_from_file(MICROWAVE)

    def caging_without_ats(request, registry, stopping, on_progress, on_preview):
        on_progress(30, 30, 4)  # caging trials, as C's, but none kept
        return sample_at_set("C", count=0)

    monkeypatch.setattr(runner_module, "run_generation", caging_without_ats)
    runner = JobRunner(store, settings)
    job = runner.submit(component_id(store, "C"))
    runner.start()
    assert runner.wait_idle(JOB_TIMEOUT_S)
    runner.stop()
    done = store.get_job(job.id)
    assert (done.status, done.caging_so_far) == ("done", 4), done.message
    assert done.first_at_visible_at is None


def test_job_with_a_missing_mesh_fails_and_the_runner_goes_on(
    settings: Settings, store: Store
) -> None:
    store.add_appliance_from_file(MICROWAVE)
    for name in ("C", "B"):
        store.mesh_path(store.get_component(component_id(store, name))).unlink()
    events = Events()
    runner = JobRunner(store, settings, events)
    runner.start()
    first = runner.submit(component_id(store, "A"))  # B and C are its obstacles
    second = runner.submit(component_id(store, "C"))
    assert runner.wait_idle(JOB_TIMEOUT_S)
    runner.stop()
    for job in (first, second):
        failed = store.get_job(job.id)
        assert failed.status == "failed" and "is missing from the data dir" in failed.message
        assert events.of(job.id)[-1]["status"] == "failed"
    assert "component_C" not in store.get_job(second.id).message  # names the stored file
    with pytest.raises(GenerationJobError, match="meshes/.* of component 'C'"):
        scene_spec_for_component(store, component_id(store, "C"))
    assert store.latest_at_set(component_id(store, "C")) is None
    with pytest.raises(NotFoundError):
        runner.submit(999)


def test_initial_data_on_a_fresh_data_dir(settings: Settings, store: Store) -> None:
    runner = JobRunner(store, settings)
    jobs = runner.ensure_initial_data()
    assert [c.name for c in store.list_components()] == ["A", "B", "C"]
    assert [j.status for j in jobs] == ["queued"] * 3
    assert runner.ensure_initial_data() == []  # already registered and queued
    runner.stop()  # never started: the queued jobs are failed, nothing is left queued
    assert {store.get_job(j.id).status for j in jobs} == {"failed"}

    restarted = JobRunner(store, settings)  # no ATs yet: queued again, appliance not duplicated
    assert len(restarted.ensure_initial_data()) == 3 and len(store.list_appliances()) == 1
    restarted.stop()


def test_stop_abandons_the_running_job(settings: Settings, store: Store) -> None:
    store.add_appliance_from_file(MICROWAVE)
    events = Events()
    runner = JobRunner(store, settings, events)
    job = runner.submit(component_id(store, "C"), trials=400)
    queued = runner.submit(component_id(store, "B"))
    runner.start()
    deadline = time.monotonic() + 20
    while not any(e.get("status") == "running" for e in events.of(job.id)):
        assert time.monotonic() < deadline
        time.sleep(0.02)
    runner.stop()
    assert "during generation" in store.get_job(job.id).message
    assert "before the job ran" in store.get_job(queued.id).message
    assert store.latest_at_set(component_id(store, "C")) is None


def test_preview_is_shown_first_and_not_stored(tmp_path: Path, database_url: str) -> None:
    settings = Settings(
        data_dir=tmp_path,
        database_url=database_url,
        generation_trials=2 * CUBE_TRIALS,
        generation_preview_trials=CUBE_TRIALS,
        generation_candidates=CUBE_CANDIDATES,
        generation_workers=1,
    )
    store = Store.from_settings(settings)
    try:
        store.add_appliance_from_file(MICROWAVE)
        events = Events()
        previews_at: list[datetime] = []

        def on_event(event: dict) -> None:
            if event["type"] == "preview":
                previews_at.append(datetime.now(UTC))
            events(event)

        runner = JobRunner(store, settings, on_event)
        cube = _holdable_cube(store)
        job = runner.submit(cube)
        runner.start()
        assert runner.wait_idle(timeout=JOB_TIMEOUT_S)
        runner.stop()
        kinds = [e["type"] for e in events.of(job.id) if e["type"] in ("preview", "ats")]
        # The preview (growing as its grasps are validated) comes before the full set.
        assert kinds[-1] == "ats" and kinds[:-1] and set(kinds[:-1]) == {"preview"}
        previews = [e["at_set"] for e in events.of(job.id) if e["type"] == "preview"]
        for preview in previews:
            assert preview.stats.trials_run == CUBE_TRIALS and preview.templates
        ids = [tuple(t.id for t in p.templates) for p in previews]
        assert len(set(ids)) == len(ids)  # a preview is sent again only when its ATs changed
        final = store.latest_at_set(cube)
        assert final is not None and final.stats.trials_run == 2 * CUBE_TRIALS
        assert len(store.list_jobs()) == 1
        done = store.get_job(job.id)  # its ATs were first shown with its first preview
        assert abs((done.first_at_visible_at - previews_at[0]).total_seconds()) < 0.5
        assert done.first_at_visible_at < done.finished_at
    finally:
        store.close()
