"""`GET /api/teleop` carries the live alignment onto the locked AT, the same numbers as the
Target panel's gauges, on a running console; none without a lock."""

from __future__ import annotations

import math
import time
from collections.abc import Iterator

import numpy as np
import pytest

from operator_ui.alignment import STAGES
from operator_ui.guidance import FLEXION_ACTUATORS
from tests.server.conftest import RunningApp, app_with_sample_sets


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningApp]:
    yield from app_with_sample_sets(tmp_path_factory, "alignment-api")


def _alignment(app: RunningApp) -> dict | None:
    response = app.client.get("/api/teleop")
    assert response.status_code == 200, response.text
    return response.json()["alignment"]


def _wait(predicate, timeout: float = 20.0):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value or time.monotonic() > deadline:
            return value
        time.sleep(0.05)


def test_alignment_follows_the_lock(app: RunningApp) -> None:
    client = app.client
    client.delete("/api/lock")
    assert _wait(lambda: _alignment(app) is None)
    component = next(c for c in client.get("/api/components").json() if c["name"] == "A")
    at = client.get(f"/api/components/{component['id']}/ats").json()[0]
    locked = client.put("/api/lock", json={"at_id": at["id"], "confirm_unreachable": True})
    assert locked.status_code == 200, locked.text

    body = _wait(lambda: _alignment(app))
    assert body is not None, "no alignment in /api/teleop after the lock"
    assert body["stage"] in STAGES and body["goal"] in ("pre-grasp", "grasp")
    for pose in ("pregrasp", "grasp"):
        numbers = [*body[pose]["position_mm"], body[pose]["distance_mm"]]
        assert all(math.isfinite(v) for v in numbers)
        assert body[pose]["distance_mm"] == pytest.approx(
            float(np.linalg.norm(body[pose]["position_mm"])), rel=1e-9
        )
    commanded = [at["actuation"][i] for i in FLEXION_ACTUATORS]
    assert [f["commanded"] for f in body["fingers"]] == commanded

    # The numbers are the live robot's: the same cycle's palm pose gives the same grasp error.
    console = app.console
    with console._lock:
        vis_T_palm = console.scene.robot.vis_T_palm.copy()
        target = console.targets.locked.vis_T_palm
        same_cycle = console.teleop.status()["alignment"]
    expected = target[:3, :3].T @ (target[:3, 3] - vis_T_palm[:3, 3]) * 1000.0
    np.testing.assert_allclose(same_cycle["grasp"]["position_mm"], expected, atol=1e-6)
    assert console.scene.gauges.content.count(f'data-stage="{same_cycle["stage"]}"') == 1

    client.delete("/api/lock")
    assert _wait(lambda: _alignment(app) is None)
    assert 'data-stage="none"' in console.scene.gauges.content
