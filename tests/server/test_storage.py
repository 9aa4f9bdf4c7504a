"""The Store: versioned schema, AT sets through the database, jobs, target lock, trials."""

from __future__ import annotations

import csv
import dataclasses
import io
import threading
from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import inspect, text
from sqlalchemy.dialects import postgresql
from sqlalchemy.schema import CreateTable

from server.storage import (
    CSV_COLUMNS,
    MIGRATIONS,
    NotFoundError,
    StorageError,
    Store,
    current_version,
    migrate,
)
from server.storage import store as store_module
from server.storage.models import Base
from sim.affordance_template import (
    QUALITY_LEVELS,
)
from sim.at_file import set_to_dict
from tests.support.store_samples import MICROWAVE, component_id, sample_at_set

TABLES = {
    "schema_version", "appliances", "components", "at_sets", "ats", "generation_jobs",
    "target_lock", "extraction_trials", "cell_registrations", "episodes",
}  # fmt: skip


pytestmark = pytest.mark.both_backends


def open_store(database_url: str, data_dir: Path) -> Store:
    return Store(database_url, data_dir)


@pytest.fixture
def store(database_url: str, tmp_path: Path) -> Store:
    s = open_store(database_url, tmp_path)
    s.add_appliance_from_file(MICROWAVE)
    yield s
    s.close()


# --- schema --------------------------------------------------------------------------------
def test_migrations_are_versioned_and_idempotent(database_url: str, tmp_path: Path) -> None:
    s = open_store(database_url, tmp_path)
    assert s.schema_version == len(MIGRATIONS) == 6
    assert TABLES <= set(inspect(s.engine).get_table_names())
    assert migrate(s.engine) == 6  # nothing left to apply
    with s.engine.connect() as c:
        versions = c.execute(text("SELECT version FROM schema_version")).scalars().all()
        assert versions == [1, 2, 3, 4, 5, 6]
    s.close()
    again = open_store(database_url, tmp_path)  # reopening does not re-run migration 1
    assert again.schema_version == 6
    again.close()


def test_a_version_1_database_keeps_its_trials_and_offers_no_unvalidated_set(
    database_url: str, tmp_path: Path
) -> None:
    """Migration 2 on a database written before dynamic validation: the old set and its trial
    history stay, the set is no longer offered, and the lock on its AT is released."""
    s = open_store(database_url, tmp_path)
    s.add_appliance_from_file(MICROWAVE)
    cid = component_id(s, "C")
    record = s.save_at_set(cid, None, sample_at_set())
    s.add_extraction_trial(record.at_ids[0], True, "before the upgrade")
    s.set_lock(record.at_ids[0], "test")
    with s.engine.begin() as c:  # make it look like a version 1 set
        c.execute(text("UPDATE at_sets SET format_version = 1"))
        c.execute(text("DELETE FROM schema_version WHERE version = 2"))
    from server.storage.schema import _v2_validated_ats

    with s.engine.begin() as c:
        _v2_validated_ats(c)
    assert s.latest_at_set(cid) is None and not s.has_at_set(cid)
    assert s.get_lock().at_id is None
    assert s.success_rates().per_quality  # the trial history is still there
    with s.engine.connect() as c:
        assert c.execute(text("SELECT count(*) FROM extraction_trials")).scalar() == 1
    s.close()


def test_later_migrations_apply_once_in_order(database_url: str, tmp_path: Path) -> None:
    s = open_store(database_url, tmp_path)
    applied: list[int] = []
    n = len(MIGRATIONS)

    def extra_table(connection) -> None:
        applied.append(n + 1)
        connection.execute(text("CREATE TABLE extra_two (id INTEGER PRIMARY KEY)"))

    def extra_row(connection) -> None:
        applied.append(n + 2)
        connection.execute(text("INSERT INTO extra_two (id) VALUES (7)"))

    migrations = (*MIGRATIONS, (n + 1, "extra table", extra_table), (n + 2, "a row", extra_row))
    assert migrate(s.engine, migrations) == n + 2
    assert migrate(s.engine, migrations) == n + 2
    assert applied == [n + 1, n + 2] and current_version(s.engine) == n + 2
    with pytest.raises(StorageError, match="newer than this atconsole"):
        migrate(s.engine)  # the database is newer than the migrations this code knows
    with pytest.raises(StorageError, match="numbered 1, 2"):
        migrate(s.engine, (MIGRATIONS[0], (3, "gap", extra_row)))
    s.close()


# --- appliances and components -------------------------------------------------------------
def test_shipped_appliance_is_registered_with_copied_meshes(store: Store, tmp_path: Path) -> None:
    (appliance,) = store.list_appliances()
    assert appliance.name == "microwave" and len(appliance.panels) == 17
    components = store.list_components(appliance.id)
    assert [c.name for c in components] == ["A", "B", "C"]
    c = store.get_component(components[2].id)
    assert c.source == "shipped" and c.mass == pytest.approx(2.4)
    assert c.mesh_file.startswith("meshes/") and c.mesh_file.endswith(".stl")
    assert store.mesh_path(c).read_bytes() == (MICROWAVE.parent / "component_C.stl").read_bytes()
    assert c.mesh_sha256 == store_module.file_sha256(MICROWAVE.parent / "component_C.stl")
    np.testing.assert_allclose(c.appliance_T_object[:3, 3], [0.14, 0.03, 0.0605])
    with pytest.raises(StorageError, match="already registered"):
        store.add_appliance_from_file(MICROWAVE)
    assert len(list((tmp_path / "meshes").iterdir())) == 3  # the refused copy left nothing
    with pytest.raises(NotFoundError):
        store.get_component(999)


def test_uploaded_component_free_or_in_the_appliance(store: Store) -> None:
    mesh = (MICROWAVE.parent / "component_A.stl").read_bytes()
    free = store.add_uploaded_component("capacitor", mesh, 0.3)
    assert free.appliance_id is None and free.source == "upload"
    np.testing.assert_array_equal(free.appliance_T_object, np.eye(4))
    assert free.com_object.shape == (3,)  # computed from the mesh
    (appliance,) = store.list_appliances()
    placed = store.add_uploaded_component(
        "A2", MICROWAVE.parent / "component_A.stl", 0.3, com_object=(0, 0, 0),
        appliance_id=appliance.id, appliance_T_object=np.eye(4), extraction_direction=(2, 0, 0),
    )  # fmt: skip
    np.testing.assert_allclose(placed.extraction_direction, [1, 0, 0])
    assert [c.name for c in store.list_components(appliance.id)] == ["A", "B", "C", "A2"]
    with pytest.raises(StorageError, match="mass"):
        store.add_uploaded_component("x", mesh, -1.0)
    with pytest.raises(StorageError, match="appliance_T_object"):
        store.add_uploaded_component("x", mesh, 1.0, appliance_T_object=np.eye(3))
    with pytest.raises(NotFoundError):
        store.add_uploaded_component("x", mesh, 1.0, com_object=(0, 0, 0), appliance_id=42)
    assert len(store.list_components()) == 5


# --- AT sets -------------------------------------------------------------------------------
def test_at_set_round_trip_equals_the_sim_set(store: Store) -> None:
    cid = component_id(store, "C")
    assert store.latest_at_set(cid) is None
    original = sample_at_set()
    saved = store.save_at_set(cid, None, original)
    loaded = store.latest_at_set(cid)
    assert set_to_dict(loaded) == set_to_dict(original)
    for a, b in zip(loaded.templates, original.templates, strict=True):
        np.testing.assert_allclose(a.object_T_palm, b.object_T_palm, atol=1e-9)
        np.testing.assert_allclose(a.points, b.points, atol=1e-9)
        assert (a.id, a.actuation, a.quality, a.color) == (b.id, b.actuation, b.quality, b.color)
    record = store.latest_at_set_record(cid)
    assert record.at_ids == saved.at_ids and len(record.at_ids) == 5
    at = store.get_at(record.at_ids[2])
    assert at.rank == 2 and at.component_id == cid and at.template.id == original.templates[2].id
    newer = store.save_at_set(cid, None, sample_at_set(count=3, seed=1))
    assert store.latest_at_set_record(cid).id == newer.id


def test_save_at_set_is_all_or_nothing(store: Store, monkeypatch: pytest.MonkeyPatch) -> None:
    cid = component_id(store, "C")
    real = store_module._add_at_row
    calls = []

    def failing(session, at_set_id, values):
        calls.append(values["at_key"])
        if len(calls) == 3:
            raise RuntimeError("disk full")
        return real(session, at_set_id, values)

    monkeypatch.setattr(store_module, "_add_at_row", failing)
    with pytest.raises(RuntimeError, match="disk full"):
        store.save_at_set(cid, None, sample_at_set())
    assert len(calls) == 3
    assert store.latest_at_set(cid) is None
    with store.engine.connect() as c:
        assert c.execute(text("SELECT count(*) FROM ats")).scalar() == 0
        assert c.execute(text("SELECT count(*) FROM at_sets")).scalar() == 0


# --- jobs ----------------------------------------------------------------------------------
def test_job_lifecycle(store: Store) -> None:
    cid = component_id(store, "B")
    job = store.create_job(cid, 30)
    assert (job.status, job.trials_total, job.started_at) == ("queued", 30, None)
    assert store.start_job(job.id).status == "running"
    assert store.update_job_progress(job.id, 20, 30, 2).first_at_visible_at is None  # caging
    first = store.note_ats_shown(job.id).first_at_visible_at  # its ATs are shown
    assert first is not None and first.tzinfo is not None
    assert store.note_ats_shown(job.id).first_at_visible_at == first
    assert store.update_job_progress(job.id, 30, 30, 5).first_at_visible_at == first
    done = store.finish_job(job.id, "3 ATs")
    assert done.status == "done" and done.finished_at >= done.started_at >= done.created_at
    other = store.create_job(cid, 30)
    assert store.fail_job(other.id, "boom").message == "boom"
    assert [j.id for j in store.list_jobs(cid)] == [other.id, job.id]
    assert [j.id for j in store.list_jobs(statuses=["done"])] == [job.id]
    with pytest.raises(NotFoundError):
        store.get_job(999)


def test_interrupted_jobs_are_failed_on_restart(database_url: str, tmp_path: Path) -> None:
    first = open_store(database_url, tmp_path)
    first.add_appliance_from_file(MICROWAVE)
    cid = component_id(first, "A")
    running = first.start_job(first.create_job(cid, 30).id)
    first.update_job_progress(running.id, 12, 30, 1)
    queued = first.create_job(cid, 30)
    done = first.finish_job(first.create_job(cid, 30).id)
    first.close()  # a crash: nobody finished the jobs

    restarted = open_store(database_url, tmp_path)
    assert sorted(restarted.mark_interrupted_jobs_failed()) == [running.id, queued.id]
    for job_id in (running.id, queued.id):
        job = restarted.get_job(job_id)
        assert job.status == "failed" and "interrupted" in job.message
    assert restarted.get_job(running.id).trials_done == 12
    assert restarted.get_job(done.id).status == "done"
    assert restarted.mark_interrupted_jobs_failed() == []
    restarted.close()


# --- lock ----------------------------------------------------------------------------------
def test_lock_is_kept_across_restarts(database_url: str, tmp_path: Path) -> None:
    first = open_store(database_url, tmp_path)
    first.add_appliance_from_file(MICROWAVE)
    cid = component_id(first, "C")
    at_ids = first.save_at_set(cid, None, sample_at_set()).at_ids
    assert first.get_lock().at_id is None
    lock = first.set_lock(at_ids[1], "operator-1")
    assert (lock.at_id, lock.at_key, lock.component_id) == (at_ids[1], "C-000007", cid)
    with pytest.raises(NotFoundError):
        first.set_lock(123456, "operator-1")
    first.close()

    restarted = open_store(database_url, tmp_path)
    lock = restarted.get_lock()
    assert (lock.at_id, lock.locked_by) == (at_ids[1], "operator-1") and lock.locked_at
    released = restarted.set_lock(None, "operator-2")
    assert released.at_id is None and released.locked_at is None
    restarted.close()
    assert open_store(database_url, tmp_path).get_lock().at_id is None


# --- extraction trials ---------------------------------------------------------------------
def _record_table_one(store: Store) -> tuple[int, ...]:
    """Object A of Table I: 10 trials each on a High, a Medium and a Low AT (9, 10, 8 succeed)."""
    cid = component_id(store, "A")
    at_set = sample_at_set("A", count=5)
    at_ids = store.save_at_set(cid, None, at_set).at_ids
    assert [t.quality for t in at_set.templates] == ["High", "High", "Medium", "Low", "Low"]
    for at_id, successes in ((at_ids[0], 9), (at_ids[2], 10), (at_ids[4], 8)):
        for k in range(10):
            store.add_extraction_trial(at_id, k < successes, "slipped, re-grasped" if k else "")
    return at_ids


def test_success_rates_per_at_and_per_quality_level(store: Store) -> None:
    at_ids = _record_table_one(store)
    rates = store.success_rates()
    by_at = {r.at_id: r for r in rates.per_at}
    assert set(by_at) == {at_ids[0], at_ids[2], at_ids[4]}
    assert by_at[at_ids[0]].result.rate == pytest.approx(0.9)
    assert (by_at[at_ids[2]].quality, by_at[at_ids[2]].result.count) == ("Medium", 10)
    assert list(rates.per_quality) == list(QUALITY_LEVELS)
    assert {k: v.rate for k, v in rates.per_quality.items()} == pytest.approx(
        {"High": 0.9, "Medium": 1.0, "Low": 0.8}
    )
    assert store.success_rates(component_id(store, "B")).per_quality["High"].rate is None
    with pytest.raises(NotFoundError):
        store.add_extraction_trial(999, True)
    assert len(store.list_extraction_trials(at_ids[0])) == 10


def test_trials_export_as_csv(store: Store) -> None:
    _record_table_one(store)
    rows = list(csv.DictReader(io.StringIO(store.export_trials_csv())))
    assert len(rows) == 30 and tuple(rows[0]) == CSV_COLUMNS
    assert rows[1]["note"] == "slipped, re-grasped" and rows[0]["component"] == "A"
    assert sum(int(r["success"]) for r in rows) == 27
    assert {r["quality"] for r in rows} == {"High", "Medium", "Low"}


def test_history_reads_a_page_at_a_time(store: Store) -> None:
    """Trials, jobs and episodes newest first, `limit` at a time, each page below the last id
    of the previous one, filtered by AT or component; every row once."""
    from server.storage.episode_store import EpisodeStore

    at_ids = _record_table_one(store)
    everything = [t.id for t in store.list_extraction_trials()][::-1]

    def walk(read, limit: int) -> list[int]:
        seen: list[int] = []
        while page := read(limit, seen[-1] if seen else None):
            assert len(page) <= limit
            seen += page
        return seen

    assert walk(lambda n, b: [t.trial_id for t in store.trial_page(n, b)], 7) == everything
    of_one = walk(lambda n, b: [t.trial_id for t in store.trial_page(n, b, at_id=at_ids[2])], 4)
    assert of_one == [t.id for t in store.list_extraction_trials(at_ids[2])][::-1]
    assert store.trial_page(5, component_id=component_id(store, "B")) == []
    line = store.trial_page(1)[0]
    assert (line.at_id, line.quality, line.component) == (at_ids[4], "Low", "A")

    cid = component_id(store, "C")
    jobs = [store.create_job(cid if k % 2 else component_id(store, "B"), 30).id for k in range(9)]
    paged = walk(lambda n, b: [j.id for j in store.list_jobs(limit=n, before=b)], 4)
    assert paged == jobs[::-1]
    of_c = [job_id for k, job_id in enumerate(jobs) if k % 2][::-1]
    assert [j.id for j in store.list_jobs(cid, limit=2)] == of_c[:2]
    assert [j.id for j in store.list_jobs(cid, limit=2, before=of_c[1])] == of_c[2:4]

    episodes = EpisodeStore(store)
    opened = [episodes.open_episode(f"episodes/e{k}", "console", None).id for k in range(5)]
    assert walk(lambda n, b: [e.id for e in episodes.list_episodes(n, b)], 2) == opened[::-1]


def test_latest_ats_carry_their_database_ids(store: Store) -> None:
    cid = component_id(store, "C")
    assert store.latest_ats(cid) == []
    saved = store.save_at_set(cid, None, sample_at_set())
    ats = store.latest_ats(cid)
    assert [a.id for a in ats] == list(saved.at_ids) and [a.rank for a in ats] == list(range(5))
    assert store.get_at(ats[3].id).template.id == ats[3].template.id


def test_one_store_shared_by_threads(store: Store) -> None:
    cid = component_id(store, "C")
    at_ids = store.save_at_set(cid, None, sample_at_set()).at_ids
    job = store.start_job(store.create_job(cid, 100).id)
    errors: list[BaseException] = []

    def work(k: int) -> None:
        try:
            for i in range(15):
                if k == 0:
                    store.update_job_progress(job.id, i, 100, i // 3)
                elif k == 1:
                    store.set_lock(at_ids[i % 5], f"op-{k}")
                else:
                    store.add_extraction_trial(at_ids[i % 5], i % 2 == 0)
                    store.success_rates()
        except BaseException as e:
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert store.get_job(job.id).trials_done == 14
    assert len(store.list_extraction_trials()) == 30


def test_schema_has_nothing_sqlite_specific() -> None:
    dialect = postgresql.dialect()
    for table in Base.metadata.sorted_tables:
        ddl = str(CreateTable(table).compile(dialect=dialect))
        assert "CREATE TABLE" in ddl
    assert "JSON" in str(CreateTable(Base.metadata.tables["ats"]).compile(dialect=dialect))


def test_a_set_without_ats_keeps_the_grasps_that_did_not_hold(
    database_url: str, tmp_path: Path
) -> None:
    s = open_store(database_url, tmp_path)
    s.add_appliance_from_file(MICROWAVE)
    failing = [
        dataclasses.replace(t, validation=dataclasses.replace(t.validation, extracted=False))
        for t in sample_at_set(count=3).templates
    ]
    empty = dataclasses.replace(sample_at_set(count=0), not_holding=tuple(failing))
    record = s.save_at_set(component_id(s, "C"), None, empty)
    stored = s.latest_at_set(component_id(s, "C"))
    assert stored is not None and stored.templates == () and record.at_ids == ()
    assert [t.id for t in stored.not_holding] == [t.id for t in failing]
    assert not any(t.validation.extracted for t in stored.not_holding)
    s.close()
