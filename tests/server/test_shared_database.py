"""Several consoles on one database (SQLite file and a real PostgreSQL server): job claims from
concurrent processes never hand one job to two workers; a console killed during a job leaves it
failed at its restart (or, seen from another console, once its heartbeat is stale), never
"running"; a live console's jobs are left alone; a lock taken by one served console is seen by
another."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import httpx
import pytest

from assets import asset_path
from server.core.settings import Settings
from server.jobs.runner import JobRunner, job_owner
from server.storage import Store
from tests.server.conftest import JOB_TIMEOUT_S
from tests.server.served_console import serve
from tests.support.store_samples import component_id, sample_at_set, seed_store
from tests.teleop.waiting import wait_until

ROOT = Path(__file__).resolve().parents[2]
MICROWAVE = asset_path("appliances", "microwave", "microwave.yaml")
pytestmark = pytest.mark.both_backends

CLAIMER = textwrap.dedent(
    """
    import json, sys
    from server.storage import Store

    store = Store(sys.argv[1], sys.argv[2])
    print("ready", flush=True)
    sys.stdin.readline()  # every claimer starts at once
    claimed = []
    while (job := store.claim_next_job(owner=sys.argv[3])) is not None:
        claimed.append(job.id)
    print(json.dumps(claimed), flush=True)
    store.close()
    """
)

GENERATING_CONSOLE = textwrap.dedent(
    """
    import sys, threading
    from server.jobs.runner import JobRunner
    from server.core.settings import Settings
    from server.storage import Store

    settings = Settings(data_dir=sys.argv[2], database_url=sys.argv[1], generation_trials=5000,
                        generation_candidates=6, generation_workers=1)
    store = Store.from_settings(settings)
    runner = JobRunner(store, settings, heartbeat_s=0.2)
    component = next(c.id for c in store.list_components() if c.name == "C")
    runner.submit(component)
    runner.start()
    threading.Event().wait()  # until killed
    """
)


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(ROOT)}


def test_concurrent_claims_never_hand_one_job_to_two_workers(
    database_url: str, tmp_path: Path
) -> None:
    store = Store(database_url, tmp_path / "data")
    store.add_appliance_from_file(MICROWAVE)
    cid = component_id(store, "A")
    job_ids = [store.create_job(cid, 30).id for _ in range(60)]
    claimers = [
        subprocess.Popen(
            [sys.executable, "-c", CLAIMER, database_url, str(tmp_path / "data"), f"worker-{k}"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=_env(),
            cwd=ROOT,
        )  # fmt: skip
        for k in range(3)
    ]
    try:
        for claimer in claimers:
            assert claimer.stdout.readline().strip() == "ready"
        for claimer in claimers:
            claimer.stdin.write("go\n")
            claimer.stdin.flush()
        results = [json.loads(claimer.communicate(timeout=300)[0]) for claimer in claimers]
    finally:
        for claimer in claimers:
            if claimer.poll() is None:
                claimer.kill()
    claimed = [job_id for result in results for job_id in result]
    assert sorted(claimed) == job_ids  # every job claimed, none twice
    for k, result in enumerate(results):  # each claim is recorded as its claimer's
        assert {store.get_job(j).status for j in result} <= {"running"}
        assert all(store.get_job(j).started_at is not None for j in result), k
    assert store.claim_next_job() is None and store.claim_job(job_ids[0]) is None
    store.close()


def _runner_settings(database_url: str, data_dir: Path) -> Settings:
    return Settings(
        data_dir=data_dir, database_url=database_url, generation_trials=30,
        generation_candidates=6, generation_workers=1,
    )  # fmt: skip


def test_a_console_killed_during_a_job_leaves_it_failed_at_restart(
    database_url: str, tmp_path: Path
) -> None:
    data_dir = tmp_path / "console-1"
    store = Store(database_url, data_dir)
    store.add_appliance_from_file(MICROWAVE)
    console = subprocess.Popen(
        [sys.executable, "-c", GENERATING_CONSOLE, database_url, str(data_dir)],
        env=_env(), cwd=ROOT, start_new_session=True,
    )  # fmt: skip
    try:
        assert wait_until(
            lambda: any(j.status == "running" and j.trials_done > 0 for j in store.list_jobs()),
            JOB_TIMEOUT_S,
            0.2,
        ), "the console never got its job running"
    finally:
        os.killpg(console.pid, signal.SIGKILL)  # a crash: nothing finishes the job
        console.wait(timeout=30)
    (job,) = store.list_jobs()
    assert store.get_job(job.id).status == "running"  # what the crash left in the database

    # Another console on the same database leaves it alone while its heartbeat is fresh ...
    other = JobRunner(store, _runner_settings(database_url, tmp_path / "console-2"))
    assert store.get_job(job.id).status == "running"
    other.stop()
    # ... and the killed console, started again on its data dir, fails it at once.
    restarted = JobRunner(store, _runner_settings(database_url, data_dir))
    failed = store.get_job(job.id)
    assert failed.status == "failed" and "interrupted" in failed.message
    assert failed.trials_done > 0 and failed.finished_at is not None
    restarted.stop()
    store.close()


def test_another_console_fails_a_vanished_consoles_job_once_its_heartbeat_is_stale(
    database_url: str, tmp_path: Path
) -> None:
    store = Store(database_url, tmp_path / "data")
    store.add_appliance_from_file(MICROWAVE)
    cid = component_id(store, "B")
    vanished = store.claim_job(store.create_job(cid, 30, owner="elsewhere:/data").id, "elsewhere")
    beating = JobRunner(store, _runner_settings(database_url, tmp_path / "alive"), heartbeat_s=0.1)
    assert beating.owner == job_owner(tmp_path / "alive")
    alive = store.claim_job(store.create_job(cid, 30, owner=beating.owner).id, beating.owner)
    assert vanished is not None and alive is not None
    beating.start()  # refreshes its own job's heartbeat; the other one gets none
    watcher = JobRunner(
        store, _runner_settings(database_url, tmp_path / "watcher"),
        heartbeat_s=0.1, stale_after_s=2.0,
    )  # fmt: skip
    watcher.start()
    try:
        assert wait_until(lambda: store.get_job(vanished.id).status == "failed", 60.0, 0.05)
        assert "stopped refreshing" in store.get_job(vanished.id).message
        assert store.get_job(alive.id).status == "running"  # its console is alive
        before = store.get_job(alive.id).heartbeat_at
        assert wait_until(lambda: store.get_job(alive.id).heartbeat_at > before, 30.0, 0.05)
    finally:
        watcher.stop()
        beating.stop()
        store.close()


@pytest.mark.postgresql_only
def test_a_lock_taken_on_one_console_is_seen_by_another(databases, tmp_path: Path) -> None:
    first_dir, second_dir = tmp_path / "first" / "data", tmp_path / "second" / "data"
    url = databases.new_url(tmp_path / "shared")
    seed_store(first_dir, (sample_at_set(p, 3, seed=2) for p in ("A", "B", "C")), url)
    shutil.copytree(first_dir, second_dir)  # the meshes each console reads from its data dir
    first = serve(tmp_path / "first", database_url=url)
    try:
        second = serve(tmp_path / "second", database_url=url)
        try:
            ats = httpx.get(f"{first.url}/api/components").json()
            c = next(c for c in ats if c["name"] == "C")
            at = httpx.get(f"{first.url}/api/components/{c['id']}/ats").json()[1]
            body = {"at_id": at["id"], "by": "console one", "confirm_unreachable": True}
            taken = httpx.put(f"{first.url}/api/lock", json=body, timeout=30)
            assert taken.status_code == 200, taken.text
            seen = httpx.get(f"{second.url}/api/lock", timeout=30).json()
            assert (seen["at_id"], seen["locked_by"]) == (at["id"], "console one"), seen
            released = httpx.delete(f"{second.url}/api/lock", timeout=30)
            assert released.status_code == 200
            assert httpx.get(f"{first.url}/api/lock", timeout=30).json()["at_id"] is None
        finally:
            second.stop()
    finally:
        first.stop()


@pytest.mark.postgresql_only
def test_concurrent_uploads_on_two_consoles_each_run_once_by_their_own_console(
    databases, tmp_path: Path
) -> None:
    """Three uploads at once on each of two consoles sharing one PostgreSQL: six components and
    six jobs, each job owned and run to its end by the console that took the upload. The two
    data dirs share one meshes folder, as docs/console.md says they must: a part's generation
    scene holds every other part of its appliance, whichever console stored it."""
    from tests.server.test_api import box_stl, fields_json

    url = databases.new_url(tmp_path / "shared")
    first, second = tmp_path / "first" / "data", tmp_path / "second" / "data"
    seed_store(first, (), url)
    shutil.copytree(first, second)
    meshes = tmp_path / "meshes"
    shutil.move(first / "meshes", meshes)
    shutil.rmtree(second / "meshes")
    for data_dir in (first, second):
        (data_dir / "meshes").symlink_to(meshes, target_is_directory=True)
    consoles = [
        serve(tmp_path / name, database_url=url, generation_trials="30")
        for name in ("first", "second")
    ]
    answers: dict[str, dict] = {}

    def upload(console, name: str) -> None:
        response = httpx.post(
            f"{console.url}/api/components",
            files={"mesh": ("part.stl", box_stl(), "application/octet-stream")},
            data={"fields": fields_json(name=name)},
            timeout=120,
        )
        answers[name] = {"status": response.status_code, "body": response.json()}

    try:
        threads = [
            threading.Thread(target=upload, args=(console, f"box {k}-{i}"))
            for k, console in enumerate(consoles)
            for i in range(3)
        ]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join(180)
        assert [a["status"] for a in answers.values()] == [202] * 6, answers
        job_ids = {name: a["body"]["job_id"] for name, a in answers.items()}
        components = {a["body"]["component"]["id"] for a in answers.values()}
        assert len(set(job_ids.values())) == 6 and len(components) == 6
        store = Store(url, tmp_path / "reader")
        try:
            owners = {
                k: job_owner(consoles[k].data_dir) for k in range(len(consoles))
            }  # the console (machine and data dir) that queued each job runs it

            def all_ended() -> bool:
                return all(store.get_job(j).status in ("done", "failed") for j in job_ids.values())

            assert wait_until(all_ended, JOB_TIMEOUT_S, period=0.5), [
                store.get_job(j).status for j in job_ids.values()
            ]
            for name, job_id in job_ids.items():
                job = store.get_job(job_id)
                k = int(name.split()[1].split("-")[0])
                assert job.status == "done", job.message
                assert job.owner == owners[k], (name, job.owner)
        finally:
            store.close()
    finally:
        for console in consoles:
            console.stop()
