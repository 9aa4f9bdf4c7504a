"""Demonstrations through the console: a teleoperated session on the embedded default records
episodes named after the operator and the locked AT, ended by the trial outcome and by stop;
the API lists them and downloads them as a LeRobotDataset zip; `atconsole demos export`
writes the same; bad ids are clear 4xx answers / exit code 2; a crash leaves an incomplete
episode that the next start closes."""

from __future__ import annotations

import io
import json
import zipfile

import pytest

from server.cli import main as cli
from server.core.settings import get_settings
from server.demos import episode_file
from tests.server.test_teleop_api import Operator, status, wait_for

pq = pytest.importorskip("pyarrow.parquet")
pytestmark = pytest.mark.both_backends


def _first_at(client) -> int:
    for component in client.get("/api/components").json():
        ats = client.get(f"/api/components/{component['id']}/ats").json()
        if ats:
            return ats[0]["id"]
    raise AssertionError("no ATs were generated")


def test_a_session_records_episodes_ended_by_the_outcome_and_by_stop(
    running_app, tmp_path, monkeypatch, caplog
) -> None:
    client = running_app.client
    at_id = _first_at(client)
    operator = Operator(running_app)
    try:
        lock = {"at_id": at_id, "confirm_unreachable": True}  # reachable or not in the cell
        assert client.put("/api/lock", json=lock).is_success
        assert operator.post("/api/teleop/start").is_success
        held = operator.post("/api/teleop/deadman", json={"held": True})
        assert held.is_success, held.text
        first = wait_for(running_app, lambda s: s["hand_commands"] > 10, timeout=20.0)
        assert first["hand_commands"] > 10
        trial = client.post("/api/trials", json={"success": True, "note": "clean pull"})
        assert trial.status_code == 201, trial.text
        sent = status(running_app)["hand_commands"]
        wait_for(running_app, lambda s: s["hand_commands"] > sent + 5, timeout=20.0)
    finally:
        operator.post("/api/teleop/stop")
        operator.release()
    listed = client.get("/api/demos").json()["episodes"]
    stopped, outcome = listed[0], listed[1]
    assert outcome["outcome"] == "success" and outcome["note"] == "clean pull"
    assert outcome["trial_id"] == trial.json()["id"] and outcome["at_id"] == at_id
    assert outcome["operator"] == "operator" and outcome["complete"]
    assert outcome["samples"] > 10 and outcome["counts"]["cycles"]["dropped"] == 0
    assert stopped["outcome"] is None and stopped["complete"] and stopped["samples"] > 0
    assert stopped["at_id"] == at_id and not stopped["recording"]
    # The episode's samples hold what the loop wrote to the hand.
    record = running_app.console.demos.episodes.get_episode(outcome["id"])
    lines = episode_file.read_lines(
        running_app.settings.data_dir / record.directory / episode_file.SAMPLES
    ).records
    written = [r["hand_command"] for r in lines if r.get("hand_command")]
    assert len(written) >= 10 and all(len(p) == 7 for p in written)

    noted = client.patch(f"/api/demos/{stopped['id']}", json={"note": "operator let go"})
    assert noted.json()["note"] == "operator let go"

    ids = f"{outcome['id']},{stopped['id']}"
    download = client.get(f"/api/demos/export.zip?episodes={ids}")
    assert download.status_code == 200 and download.headers["content-type"] == "application/zip"
    with zipfile.ZipFile(io.BytesIO(download.content)) as archive:
        info = json.loads(archive.read("meta/info.json"))
        data = pq.read_table(io.BytesIO(archive.read("data/chunk-000/file-000.parquet")))
        names = set(archive.namelist())
    assert info["codebase_version"] == "v3.0" and info["total_episodes"] == 2
    assert data.num_rows == info["total_frames"] > 0
    assert "meta/episodes/chunk-000/file-000.parquet" in names and "meta/tasks.parquet" in names

    for query, code in (("", 422), ("abc", 422), ("1,,x", 422), ("999999", 404),
                        (str(2**64), 422)):  # fmt: skip
        answer = client.get(f"/api/demos/export.zip?episodes={query}")
        assert answer.status_code == code, (query, answer.text)
        assert answer.json()["detail"]
    assert client.get("/api/demos/999999").status_code == 404

    monkeypatch.setenv("ATCONSOLE_DATA_DIR", str(running_app.settings.data_dir))
    monkeypatch.setenv("ATCONSOLE_DATABASE_URL", running_app.settings.database_url)
    get_settings.cache_clear()
    try:
        out = tmp_path / "cli-export"
        argv = ["demos", "export", "--format", "lerobot", "--out", str(out), "--episodes"]
        assert cli.main([*argv, str(outcome["id"])]) == 0
        assert json.loads((out / "meta/info.json").read_text())["total_episodes"] == 1
        assert cli.main([*argv, "999999"]) == 2
        assert "no episodes with ids [999999]" in caplog.text
        assert cli.main([*argv[:-1], "--episodes", ""]) == 2
    finally:
        get_settings.cache_clear()


def test_a_crashed_episode_is_closed_as_incomplete_at_the_next_start(running_app) -> None:
    demos = running_app.console.demos
    record = demos.episodes.open_episode("episodes/crashed-session", "console-9", None)
    directory = running_app.settings.data_dir / record.directory
    episode_file.write_header(directory, {"episode_id": record.id})
    line = episode_file.encode_line({"kind": "cycle", "t": 1.0, "arm_measured": [0.0] * 7})
    (directory / episode_file.SAMPLES).write_bytes(line * 3 + line[:9])
    running_app.restart()  # as after a crash: the row was never closed
    recovered = running_app.client.get(f"/api/demos/{record.id}").json()
    assert recovered["complete"] is False and recovered["recording"] is False
    assert recovered["samples"] == 3 and recovered["counts"]["dropped_bytes"] == 9
