"""Schema upgrades on both back ends: a database of the previous schema version (4, before
jobs had an owner and a heartbeat) with appliances, ATs, jobs, trials, the lock and an episode
is upgraded in place and keeps all of it; a database newer than this code is refused, by the
Store and by `atconsole serve`, with a message saying so."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from sqlalchemy import inspect, text

from assets import asset_path
from server.core.settings import Settings
from server.jobs.runner import JobRunner
from server.storage import MIGRATIONS, StorageError, Store, current_version, make_engine
from server.storage.episode_store import EpisodeStore
from server.storage.schema import check_database
from sim.at_file import set_to_dict
from tests.support.store_samples import component_id, sample_at_set

ROOT = Path(__file__).resolve().parents[2]
MICROWAVE = asset_path("appliances", "microwave", "microwave.yaml")
PREVIOUS = len(MIGRATIONS) - 1
pytestmark = pytest.mark.both_backends


def _as_previous_version(database_url: str) -> None:
    """Turn a current database back into what schema version 5 wrote: the same tables without
    the AT sets' kept caging grasps that did not hold (`not_holding`), version 6 not recorded."""
    assert PREVIOUS == 5, "update this test's downgrade to the new latest migration"
    engine = make_engine(database_url)
    with engine.begin() as c:
        c.execute(text("ALTER TABLE at_sets DROP COLUMN not_holding"))
        c.execute(text("DELETE FROM schema_version WHERE version = 6"))
    columns = {c["name"] for c in inspect(engine).get_columns("at_sets")}
    assert "not_holding" not in columns and current_version(engine) == PREVIOUS
    engine.dispose()


def test_a_previous_version_database_is_upgraded_in_place(
    database_url: str, tmp_path: Path
) -> None:
    old = Store(database_url, tmp_path)
    old.add_appliance_from_file(MICROWAVE)
    cid = component_id(old, "C")
    at_set = sample_at_set()
    saved = old.save_at_set(cid, None, at_set)
    old.add_extraction_trial(saved.at_ids[0], True, "before the upgrade")
    old.set_lock(saved.at_ids[1], "operator-1")
    running = old.start_job(old.create_job(cid, 30).id)
    done = old.finish_job(old.start_job(old.create_job(cid, 30).id).id, "3 ATs")
    episode = EpisodeStore(old).open_episode("episodes/old", "console-1", saved.at_ids[1])
    old.close()
    _as_previous_version(database_url)

    upgraded = Store(database_url, tmp_path)
    try:
        assert upgraded.schema_version == len(MIGRATIONS) == PREVIOUS + 1
        columns = {c["name"] for c in inspect(upgraded.engine).get_columns("generation_jobs")}
        assert {"owner", "heartbeat_at"} <= columns
        assert "ix_generation_jobs_owner" in {
            i["name"] for i in inspect(upgraded.engine).get_indexes("generation_jobs")
        }
        assert set_to_dict(upgraded.latest_at_set(cid)) == set_to_dict(at_set)
        assert [t.note for t in upgraded.list_extraction_trials()] == ["before the upgrade"]
        assert upgraded.get_lock().at_id == saved.at_ids[1]
        assert EpisodeStore(upgraded).get_episode(episode.id).directory == "episodes/old"
        old_running = upgraded.get_job(running.id)
        assert (old_running.status, old_running.owner) == ("running", None)
        # A job of no owner was left by a console of the previous version: failed at start.
        runner = JobRunner(upgraded, Settings(data_dir=tmp_path, database_url=database_url))
        assert upgraded.get_job(running.id).status == "failed"
        assert upgraded.get_job(done.id).status == "done"
        claimed = upgraded.claim_job(upgraded.create_job(cid, 30, owner=runner.owner).id, "me")
        assert claimed is not None and claimed.owner == "me" and claimed.heartbeat_at
        runner.stop()
    finally:
        upgraded.close()
    assert Store(database_url, tmp_path).schema_version == PREVIOUS + 1  # nothing re-applied


def _make_newer(database_url: str, tmp_path: Path) -> int:
    Store(database_url, tmp_path).close()
    newer = len(MIGRATIONS) + 2
    engine = make_engine(database_url)
    with engine.begin() as c:
        c.execute(
            text("INSERT INTO schema_version (version, applied_at) VALUES (:v, CURRENT_TIMESTAMP)"),
            {"v": newer},
        )
    engine.dispose()
    return newer


def test_a_newer_schema_is_refused_with_a_clear_message(database_url: str, tmp_path: Path) -> None:
    newer = _make_newer(database_url, tmp_path)
    message = f"schema version {newer} is newer than this atconsole"
    with pytest.raises(StorageError, match=message):
        Store(database_url, tmp_path)
    with pytest.raises(StorageError, match=message):
        check_database(database_url)
    env = {
        **os.environ,
        "PYTHONPATH": str(ROOT),
        "ATCONSOLE_DATA_DIR": str(tmp_path),
        "ATCONSOLE_DATABASE_URL": database_url,
    }
    served = subprocess.run(
        [sys.executable, "-m", "server.cli.main", "serve"],
        env=env, cwd=ROOT, capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert served.returncode == 2, served.stderr
    assert f"ATCONSOLE_DATABASE_URL: {database_url.split('://')[0]}" in served.stderr
    assert message in served.stderr and "upgrade atconsole" in served.stderr
    assert "Traceback" not in served.stderr
