"""The AT file's version 3 fields (extraction margin, perturbed runs) round-trip, and version 2
files (validated before them) still read, with those fields absent."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from sim import at_file
from sim.errors import ATFileError

SHIPPED = Path(__file__).resolve().parents[1] / "data" / "default_cell_ats.json"


def test_a_version_2_file_reads_without_margin_or_perturbed_runs() -> None:
    assert json.loads(SHIPPED.read_text())["version"] == 2
    sets = at_file.load(SHIPPED)
    templates = [t for s in sets for t in s.templates]
    assert templates
    for t in templates:
        v = t.validation
        assert v.extraction_margin_n is None and v.robustness_pass_rate is None
        assert v.robustness_runs == 0
        assert t.robustness == pytest.approx(0.5 * v.directions_held / 6 + 0.5 * v.extracted)


def test_the_margin_and_the_pass_rate_round_trip(tmp_path: Path) -> None:
    sets = at_file.load(SHIPPED)
    first = sets[0]
    at = first.templates[0]
    measured = replace(
        at.validation, extraction_margin_n=4.25, robustness_pass_rate=0.8125, robustness_runs=16
    )
    changed = replace(first, templates=(replace(at, validation=measured), *first.templates[1:]))
    path = tmp_path / "ats.json"
    at_file.dump([changed], path)
    document = json.loads(path.read_text())
    assert document["version"] == at_file.AT_FILE_VERSION == 3
    (loaded,) = at_file.load(path)
    v = loaded.templates[0].validation
    assert (v.extraction_margin_n, v.robustness_pass_rate, v.robustness_runs) == (4.25, 0.8125, 16)
    assert loaded.templates[0].robustness == (0.8125 if at.validation.extracted else 0.0)
    document["sets"][0]["ats"][0]["validation"]["robustness_pass_rate"] = 1.5
    path.write_text(json.dumps(document))
    with pytest.raises(ATFileError, match="robustness_pass_rate"):
        at_file.load(path)
