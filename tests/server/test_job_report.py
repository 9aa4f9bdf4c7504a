"""Upload failures say why: the job's message for a set without ATs, from its statistics and the
part's clearance to the housing; end to end for a part pushed into a corner."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pytest

from assets import asset_path
from server.jobs.generation_scene import scene_spec_for_component
from server.jobs.report import Clearance, explain_no_ats, job_summary, part_clearance
from server.storage import Store
from sim.affordance_template import ATSet
from tests.server.test_api import box_stl, fields_json, post_upload

if TYPE_CHECKING:
    from tests.server.conftest import RunningApp

CORNER_M = [0.228, 0.163, 0.0165]  # a 5 x 4 x 3 cm box 1-6 mm from the floor and two walls


@dataclass(frozen=True)
class Stats:
    """Only some of GenerationStats' fields: the report reads them defensively."""

    trials_run: int = 1500
    caging_trials: int = 0
    region_entries: int = 240
    samples_drawn: int = 4000
    rejected_precheck: dict = field(default_factory=lambda: {"housing": 2400, "self": 100})


def _empty_set(stats: object) -> ATSet:
    return ATSet("p", None, "hand", np.zeros(3), "", 0, (), stats)  # type: ignore[arg-type]


def test_zero_caging_with_a_tight_part() -> None:
    message = job_summary(_empty_set(Stats()), Clearance(0.008, "the walls"))
    assert message == (
        "0 ATs: 0 caging of 1500 trials (2500 sampled poses rejected before closing: "
        "housing 2400, self 100); the part sits 8 mm from the walls: no room for the fingers "
        "(16 mm thick)"
    )


@pytest.mark.parametrize(
    ("stats", "clearance", "expected"),
    [
        (Stats(region_entries=0, trials_run=0), None, "no surface point has room"),
        (Stats(trials_run=0), None, "every one of 4000 sampled hand poses collided"),
        (Stats(caging_trials=12), None, "12 caging of 1500 trials, none kept"),
        (Stats(), Clearance(0.0, "another part"), "touches or cuts into another part"),
        (Stats(), Clearance(0.05, "the walls"), r"0 caging of 1500 trials \(2500"),
        (object(), None, "statistics do not say why"),  # stats without those fields
    ],
)
def test_the_reason_follows_the_statistics(stats, clearance, expected: str) -> None:
    assert re.search(expected, explain_no_ats(stats, clearance))
    if clearance is not None and clearance.gap_m >= 0.016:
        assert "no room" not in explain_no_ats(stats, clearance)


def test_clearance_of_the_shipped_parts_and_a_free_one(tmp_path) -> None:
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path)
    try:
        store.add_appliance_from_file(asset_path("appliances", "microwave", "microwave.yaml"))
        ids = {c.name: c.id for c in store.list_components()}
        gap = part_clearance(scene_spec_for_component(store, ids["C"]))
        assert gap is not None and 0.0 <= gap.gap_m < 0.2
        free = store.add_uploaded_component("free", box_stl(), 0.2)
        assert part_clearance(scene_spec_for_component(store, free.id)) is None
    finally:
        store.close()


def test_a_part_in_a_corner_fails_with_the_reason(running_app: RunningApp) -> None:
    response = post_upload(
        running_app.client, box_stl(), fields_json(name="corner box", position=CORNER_M)
    )
    assert response.status_code == 202, response.text
    running_app.wait_idle()
    job = running_app.client.get(f"/api/jobs/{response.json()['job_id']}").json()
    assert job["status"] in ("failed", "done") and not job["ats_count"]
    assert "no room for the fingers" in job["message"], job["message"]
    assert "mm from the walls" in job["message"]
