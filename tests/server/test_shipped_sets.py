"""The shipped microwave's sets ship as data, checked against their generator by the digest of
its inputs; a fresh data dir loads them instead of regenerating; a preview never waits behind
another component's job; the shipped sets are worth choosing from."""

from __future__ import annotations

import dataclasses
import itertools
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from mapping.reachability import ReachabilityChecker
from operator_ui.cell import default_cell_path, load
from server.core.settings import Settings
from server.jobs.reachability import check_templates
from server.jobs.runner import JobRunner
from server.jobs.shipped_sets import (
    default_cell_specs,
    matching_shipped_set,
    shipped_config,
    shipped_sets_path,
)
from server.storage import Store
from sim import at_file
from sim import generation_inputs as inputs
from sim.grasp_opposition import approach_angle
from sim.transforms import rotation_angle_between
from tests.server.conftest import JOB_TIMEOUT_S
from tests.server.test_jobs import MICROWAVE, Events, _holdable_cube
from tests.support.store_samples import component_id

REGENERATE = "stale: run scripts/generate_shipped_sets"


@pytest.fixture(scope="module")
def shipped():
    return {s.component: s for s in at_file.load(shipped_sets_path())}


def test_the_shipped_sets_are_those_their_generator_makes_today(shipped) -> None:
    config = shipped_config()
    for spec in default_cell_specs():
        at_set = shipped[spec.component]
        stored = at_set.parameters[inputs.INPUTS_DIGEST_KEY]
        assert stored == inputs.inputs_digest(spec, config), f"{spec.component}: {REGENERATE}"
        assert matching_shipped_set(spec, config) is not None


def test_the_digest_changes_with_each_input(tmp_path: Path, monkeypatch) -> None:
    spec = default_cell_specs(["A"])[0]
    config = shipped_config()
    base = inputs.inputs_digest(spec, config)
    moved = np.array(spec.target.vertices, copy=True)
    moved[0, 0] += 1e-6
    mesh = dataclasses.replace(spec, target=dataclasses.replace(spec.target, vertices=moved))
    no_wrist = dataclasses.replace(spec, wrist=())
    heavier = dataclasses.replace(spec, mass=spec.mass * 1.01)
    neighbours = dataclasses.replace(spec, obstacles=spec.obstacles[:1])
    fewer = dataclasses.replace(config, trials=config.trials - 1)
    softer = dataclasses.replace(
        config, validation=dataclasses.replace(config.validation, friction=0.49)
    )
    digests = [
        base,
        inputs.inputs_digest(mesh, config),
        inputs.inputs_digest(no_wrist, config),
        inputs.inputs_digest(heavier, config),
        inputs.inputs_digest(neighbours, config),
        inputs.inputs_digest(spec, fewer),
        inputs.inputs_digest(spec, softer),
    ]
    assert len(set(digests)) == len(digests)
    # Not the worker count or the executor: the set does not depend on them.
    assert inputs.inputs_digest(spec, dataclasses.replace(config, workers=7)) == base
    # The hand's bytes.
    hand = tmp_path / "hand.urdf"
    hand.write_bytes(Path(spec.hand_urdf).read_bytes() + b"\n")
    assert inputs.inputs_digest(dataclasses.replace(spec, hand_urdf=str(hand)), config) != base
    # The generator's code: the sampling, the validator and the set assembly all count.
    names = {p.name for p in inputs.generator_sources()}
    for module in (
        "sampling_plan.py",
        "candidate_validation.py",
        "grasp_validation.py",
        "validation_world.py",
        "set_assembly.py",
        "grasp_opposition.py",
    ):
        assert module in names
    source = tmp_path / "module.py"
    source.write_text("x = 1\n")
    monkeypatch.setattr(inputs, "generator_sources", lambda: (source,))
    monkeypatch.setattr(inputs, "_SIM", tmp_path)
    before = inputs.code_digest()
    source.write_text("x = 2\n")
    assert inputs.code_digest() != before


def test_a_fresh_data_dir_stores_the_shipped_sets_and_queues_nothing(
    tmp_path: Path, shipped
) -> None:
    settings = Settings(data_dir=tmp_path, generation_workers=1)  # the default generation
    store = Store.from_settings(settings)
    try:
        events = Events()
        runner = JobRunner(store, settings, events, wrist=default_cell_specs(["A"])[0].wrist)
        assert runner.ensure_initial_data() == []
        for name in ("A", "B", "C"):
            stored = store.latest_at_set(component_id(store, name))
            assert stored is not None
            assert [t.id for t in stored.templates] == [t.id for t in shipped[name].templates]
        assert [e["type"] for e in events.items] == ["ats"] * 3
        assert runner.ensure_initial_data() == []  # has its sets: nothing to do
        runner.stop()
        assert store.list_jobs() == []
    finally:
        store.close()


def test_another_cells_mounting_is_generated_afresh(tmp_path: Path) -> None:
    settings = Settings(data_dir=tmp_path, generation_workers=1)
    store = Store.from_settings(settings)
    try:
        runner = JobRunner(store, settings)  # the default flange, not the default cell's wrist
        assert len(runner.ensure_initial_data()) == 3
        runner.stop()
    finally:
        store.close()


def test_an_uploads_preview_does_not_wait_behind_another_components_job(
    tmp_path: Path,
) -> None:
    settings = Settings(
        data_dir=tmp_path,
        generation_trials=1500,
        generation_preview_trials=48,
        generation_candidates=48,
        generation_workers=1,
    )
    store = Store.from_settings(settings)
    runner = None
    try:
        store.add_appliance_from_file(MICROWAVE)
        arrived = threading.Event()
        events = Events()

        def on_event(event: dict) -> None:
            events(event)
            if event["type"] == "preview" and event["component_id"] == cube:
                arrived.set()

        runner = JobRunner(store, settings, on_event)
        cube = _holdable_cube(store)
        long_job = runner.submit(component_id(store, "C"), trials=1500)
        runner.start()
        deadline = time.monotonic() + JOB_TIMEOUT_S
        while store.get_job(long_job.id).status != "running":  # C's full run has started
            assert time.monotonic() < deadline
            time.sleep(0.05)
        upload = runner.submit(cube)
        assert arrived.wait(JOB_TIMEOUT_S)
        assert store.get_job(long_job.id).status == "running"  # C is still being generated
        assert store.get_job(upload.id).trials_done == 0  # its full run waits its turn
        preview = next(e for e in events.of(upload.id) if e["type"] == "preview")["at_set"]
        assert preview.templates and preview.stats.trials_run == 48
    finally:
        if runner is not None:
            runner.stop()
        store.close()


B_HOLDS_NOTHING = pytest.mark.xfail(
    strict=True,
    reason="issue 30 open: no B grasp extracts under the tendon-driven validation (B ships 0 ATs)",
)


@pytest.mark.parametrize("name", ["A", pytest.param("B", marks=B_HOLDS_NOTHING)])
def test_the_shipped_ats_hold_and_are_pairwise_distinct(shipped, name: str) -> None:
    templates = shipped[name].templates
    assert templates, shipped[name].stats.validation.verdict
    assert all(t.validation.extracted and t.caging for t in templates)
    for a, b in itertools.combinations(templates, 2):
        assert _distinct(a, b), (a.id, b.id)


def _distinct(a, b) -> bool:
    distance = float(np.linalg.norm(a.object_T_palm[:3, 3] - b.object_T_palm[:3, 3]))
    return distance >= 0.01 or rotation_angle_between(
        a.object_T_palm, b.object_T_palm
    ) >= math.radians(15.0)


# The target of issue "Grasp truth". Not met by the shipped sets (tendon-driven validation in
# the fixture: A 4 ATs, B none); strict, so it fails as soon as regenerated sets meet it and the
# marker must go.
SET_TARGET_NOT_MET = pytest.mark.xfail(
    strict=True, reason="issue 30 open: A 4 and B 0 ATs in the shipped sets, below 6"
)


@SET_TARGET_NOT_MET
@pytest.mark.parametrize("name", ["A", "B"])
def test_a_and_b_offer_six_distinct_ats_from_two_approaches(shipped, name: str) -> None:
    templates = shipped[name].templates
    assert len(templates) >= 6, shipped[name].stats.validation.verdict
    assert all(t.validation.extracted for t in templates)
    for a, b in itertools.combinations(templates, 2):
        assert _distinct(a, b), (a.id, b.id)
    widest = max(
        approach_angle(a.object_T_palm, b.object_T_palm)
        for a, b in itertools.combinations(templates, 2)
    )
    assert widest >= math.radians(30.0)


def test_c_offers_ats_that_hold_or_says_what_grip_it_needs(shipped) -> None:
    c = shipped["C"]
    if c.templates:
        assert all(t.validation.extracted for t in c.templates)
        return
    v = c.stats.validation
    assert v.grip_needed_n is not None and v.grip_available_n is not None
    assert v.grip_needed_n > 0 and v.grip_available_n > 0
    assert f"{v.grip_needed_n:.0f} N" in v.verdict and f"{v.grip_available_n:.0f} N" in v.verdict


def test_the_default_cell_reaches_the_shipped_ats(shipped) -> None:
    cell = load(default_cell_path())
    checker = ReachabilityChecker(cell.tool0_T_palm)
    for spec in default_cell_specs():
        templates = shipped[spec.component].templates
        if not templates:
            continue
        assert spec.mesh_sha256 == shipped[spec.component].mesh_sha256
        results = check_templates(spec, cell, templates, checker)
        reachable = sum(r.reachable for r in results)
        assert reachable >= len(results) / 2, (spec.component, [r.reason for r in results])
