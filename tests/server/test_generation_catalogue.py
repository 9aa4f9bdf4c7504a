"""`atconsole generate --catalogue DIR`: one AT file per appliance, a part that fails twice is
reported while the others go on, and a second run resumes from the parts already done."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
import yaml

from assets import asset_path
from server.cli.main import main
from server.jobs import catalogue as generation_catalogue
from sim import at_file
from sim.generation import generate

MICROWAVE = Path(asset_path("appliances", "microwave", "microwave.yaml"))
TINY = ["--trials", "4", "--candidates", "1", "--keep", "1", "--workers", "1", "--no-progress"]


@pytest.fixture
def catalogue(tmp_path: Path) -> Path:
    """`small.yaml`: the shipped microwave with its part C twice (C, and D); `broken.yaml`."""
    folder = tmp_path / "catalogue"
    folder.mkdir()
    data = yaml.safe_load(MICROWAVE.read_text())
    part = next(c for c in data["components"] if c["name"] == "C")
    data["components"] = [part, {**part, "name": "D"}]
    (folder / "small.yaml").write_text(yaml.safe_dump(data))
    shutil.copy(MICROWAVE.parent / part["mesh"], folder)
    (folder / "broken.yaml").write_text("schema: not.an.appliance\n")
    return folder


def _run(folder: Path, capsys) -> tuple[int, dict[tuple[str, str], str], str]:
    """Exit code, status per (appliance, part) from the summary table, the whole summary."""
    code = main(["generate", "--catalogue", str(folder), *TINY])
    out = capsys.readouterr().out
    rows = [line.split() for line in out.splitlines()]
    statuses = {"generated", "resumed", "failed"}
    return code, {(r[0], r[1]): r[2] for r in rows if len(r) == 7 and r[2] in statuses}, out


def test_catalogue_reports_failures_and_resumes(catalogue: Path, capsys, monkeypatch) -> None:
    calls: list[str] = []

    def generate_but_d(spec, config, progress=None):
        calls.append(spec.component)
        if spec.component == "D":
            raise RuntimeError("worker lost")
        return generate(spec, config, progress)

    monkeypatch.setattr(generation_catalogue, "generate", generate_but_d)
    code, status, summary = _run(catalogue, capsys)
    assert code == 1
    assert "failed: small/D: RuntimeError: worker lost" in summary
    assert calls == ["C", "D", "D"]  # D tried twice, then reported; C went on
    assert status == {
        ("broken", "-"): "failed",
        ("small", "C"): "generated",
        ("small", "D"): "failed",
    }
    out = catalogue / "ats"
    assert not (out / "small.json").exists()  # incomplete: only its parts are kept
    assert [s.component for s in at_file.load(out / "small.parts" / "C.json")] == ["C"]

    calls.clear()
    monkeypatch.setattr(generation_catalogue, "generate", _counting(calls))
    code, status, _ = _run(catalogue, capsys)
    assert calls == ["D"]  # C resumed from its part file
    assert status[("small", "C")] == "resumed" and status[("small", "D")] == "generated"
    assert [s.component for s in at_file.load(out / "small.json")] == ["C", "D"]
    assert not (out / "small.parts").exists()

    calls.clear()
    written = (out / "small.json").stat().st_mtime_ns
    code, status, _ = _run(catalogue, capsys)
    assert calls == [] and status[("small", "D")] == "resumed"
    assert (out / "small.json").stat().st_mtime_ns == written  # a complete file is left alone
    assert code == 1  # broken.yaml is still reported


def _counting(calls: list[str]):
    def counted(spec, config, progress=None):
        calls.append(spec.component)
        return generate(spec, config, progress)

    return counted
