"""The cell over HTTP: layout, registration (stored, survives a restart, bad points refused),
reachability per AT, unreachable ATs offered last and locked only on confirmation."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from assets import asset_path
from mapping.reachability import Reachability
from operator_ui import CellLayoutError
from server.calibration.registration_bounds import RegistrationBounds, RegistrationBoundsError
from server.console.cell import ConsoleCell
from server.core.client_identity import acting_as
from server.safety.lease import ControlError
from server.storage import Store
from server.storage.cell_store import CellStore
from sim.transforms import se3
from tests.server.conftest import JOB_TIMEOUT_S, RunningApp, app_with_sample_sets, take_control
from tests.support.store_samples import component_id

if TYPE_CHECKING:
    from collections.abc import Iterator

CORNERS = [
    [-0.26, -0.19, 0.0], [0.26, -0.19, 0.0], [0.26, 0.19, 0.0], [-0.26, 0.19, 0.30],
    [0.26, -0.19, 0.30],
]  # fmt: skip
REGISTERED = se3(Rotation.from_euler("z", -85, degrees=True).as_matrix(), [0.5, -0.1, 0.62])


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningApp]:
    """A console on a data dir that already holds AT sets for the shipped parts (no jobs)."""
    yield from app_with_sample_sets(tmp_path_factory, "cell-data")


def _pairs(pose: np.ndarray) -> list[dict]:
    world = np.asarray(CORNERS) @ pose[:3, :3].T + pose[:3, 3]
    return [{"appliance": a, "world": w.tolist()} for a, w in zip(CORNERS, world, strict=True)]


def test_the_cell_is_described(app: RunningApp) -> None:
    body = app.client.get("/api/cell").json()
    assert body["name"] == "default" and body["registration"] is None
    assert np.asarray(body["world_T_appliance"]).shape == (4, 4)


def test_every_at_gets_a_reachability_and_unreachable_ones_come_last(app: RunningApp) -> None:
    console = app.console
    record = console.store.latest_at_set_record(component_id(console.store, "B"))
    results = [app.client.get(f"/api/cell/reachability/{i}").json() for i in record.at_ids]
    assert all(r["computed"] for r in results)
    # Make the set's best-ranked AT unreachable (whatever the check found for it).
    best = record.at_ids[0]
    CellStore(console.store).set_reachability(
        best, console.cell_state.runner.key, Reachability(False, "constructed: out of reach")
    )
    console.targets.select_component("B")
    shown = console.targets.shown("B")  # what every console choosing B draws, in this order
    ranked = [t.id for t in shown.at_set.templates]
    assert record.at_set.templates[0].id in shown.unreachable
    assert ranked[-1] == record.at_set.templates[0].id or len(shown.unreachable) > 1
    reachable_first = [k for k in ranked if k not in shown.unreachable]
    assert ranked[: len(reachable_first)] == reachable_first
    # The lock asks for a confirmation (409 with the reason), then takes it.
    refused = app.client.put("/api/lock", json={"at_id": best})
    assert refused.status_code == 409 and "out of reach" in refused.json()["detail"]
    assert app.client.get("/api/lock").json()["at_id"] != best
    locked = app.client.put("/api/lock", json={"at_id": best, "confirm_unreachable": True})
    assert locked.status_code == 200 and locked.json()["at_id"] == best
    app.client.delete("/api/lock")


def test_a_ghost_click_on_an_unreachable_at_needs_a_second_click(app: RunningApp) -> None:
    console = app.console
    console.targets.select_component("B")
    key = next(iter(console.targets.shown("B").unreachable))
    console.targets.lock_by_key(key)
    assert console.store.get_lock().at_id is None
    assert "not reachable" in console.scene.details_markdown.content
    console.targets.lock_by_key(key)
    assert console.store.get_lock().at_key == key
    app.client.delete("/api/lock")


def _node_position(app: RunningApp, name: str) -> np.ndarray:
    return np.asarray(app.console.viser.scene._handle_from_node_name[name].position)


def test_registration_is_stored_used_and_survives_a_restart(app: RunningApp) -> None:
    console = app.console
    a = console.store.get_component(component_id(console.store, "A"))
    at_id = console.store.latest_at_set_record(a.id).at_ids[0]
    locked = app.client.put("/api/lock", json={"at_id": at_id, "confirm_unreachable": True})
    assert locked.status_code == 200, locked.text
    old_t_map = console.scene.t_map.copy()
    old_look_at = np.array(console.scene.views["Operator view"].look_at)
    holder = take_control(app.client)
    response = app.client.post(
        "/api/cell/registration", json={"points": _pairs(REGISTERED)}, headers=holder
    )
    app.client.delete("/api/control", headers=holder)
    assert response.status_code == 201, response.text
    # Drawn at once where the registration puts it: the parts, the camera presets, the lock.
    np.testing.assert_allclose(console.scene.t_map, REGISTERED, atol=1e-9)
    world_T_a = REGISTERED @ a.appliance_T_object
    np.testing.assert_allclose(_node_position(app, "/appliance/components/A"), world_T_a[:3, 3])
    moved = REGISTERED @ np.linalg.inv(old_t_map) @ np.append(old_look_at, 1.0)
    np.testing.assert_allclose(console.scene.views["Operator view"].look_at, moved[:3], atol=1e-9)
    template = console.targets.locked.template
    np.testing.assert_allclose(
        console.targets.locked.vis_T_palm, world_T_a @ template.object_T_palm, atol=1e-9
    )
    app.client.delete("/api/lock")
    body = response.json()
    np.testing.assert_allclose(body["world_T_appliance"], REGISTERED, atol=1e-9)
    assert body["registration"]["points"] == 5 and max(body["registration"]["residuals_m"]) < 1e-9
    assert app.console.cell_state.runner.wait_idle(JOB_TIMEOUT_S)  # reachability recomputed for it
    app.restart()
    again = app.client.get("/api/cell").json()
    np.testing.assert_allclose(again["world_T_appliance"], REGISTERED, atol=1e-9)
    np.testing.assert_allclose(app.console.scene.t_map, REGISTERED, atol=1e-9)  # drawn there
    assert app.console.cell_state.runner.wait_idle(JOB_TIMEOUT_S)


@pytest.mark.parametrize(
    ("body", "status"),
    [
        ({"points": _pairs(REGISTERED)[:2]}, 422),  # too few
        (
            {
                "points": [
                    {"appliance": [0.1 * i, 0, 0], "world": [0.1 * i, 0, 0]} for i in range(4)
                ]
            },
            422,
        ),
        ({"points": [{"appliance": [0, 0, 1e9], "world": [0, 0, 0]}] * 3}, 422),
        ({"points": "three"}, 422),
    ],
)
def test_bad_registrations_are_refused(app: RunningApp, body: dict, status: int) -> None:
    before = app.client.get("/api/cell").json()
    holder = take_control(app.client)
    response = app.client.post("/api/cell/registration", json=body, headers=holder)
    app.client.delete("/api/control", headers=holder)
    assert response.status_code == status
    assert app.client.get("/api/cell").json() == before  # nothing changed


def test_a_bystander_cannot_register_the_cell(app: RunningApp) -> None:
    """Registration moves the workspace guard: without control (or with a name only, or while
    another holds it) it is refused and nothing is stored."""
    before = app.client.get("/api/cell").json()
    body = {"points": _pairs(se3(np.eye(3), [10.0, 0.0, 0.6]))}  # 10 m off
    assert app.client.post("/api/cell/registration", json=body).status_code == 409
    holder = take_control(app.client, name="operator")
    try:
        for headers in ({}, {"X-Atconsole-Client": "operator"}):
            refused = app.client.post("/api/cell/registration", json=body, headers=headers)
            assert refused.status_code == 409 and "operator holds control" in refused.text
    finally:
        app.client.delete("/api/control", headers=holder)
    assert app.client.get("/api/cell").json() == before


def test_non_finite_points_and_unknown_ats_are_refused(app: RunningApp) -> None:
    pairs = _pairs(REGISTERED)
    text = json.dumps({"points": pairs}).replace(str(pairs[0]["world"][0]), "NaN", 1)
    response = app.client.post(
        "/api/cell/registration", content=text, headers={"content-type": "application/json"}
    )  # refused before control is asked for
    assert response.status_code == 422
    assert app.client.get("/api/cell/reachability/987654").status_code == 404
    assert app.client.get(f"/api/cell/reachability/{2**63}").status_code == 422


def test_a_bad_cell_setting_is_a_clear_error(tmp_path: Path) -> None:
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path)
    with pytest.raises(CellLayoutError, match="cannot read cell file"):
        ConsoleCell(str(tmp_path / "missing.yaml"), store, None)
    store.close()


def test_pointer_registration_from_jogged_postures(tmp_path: Path) -> None:
    """The console's pointer registration: postures whose pointer tip is on the casing corners
    of a known pose (IK on the pointer tip) give that pose back."""
    from mapping.arm_ik import ArmIK, IKConfig
    from mapping.registration import POINTER_TIP_IN_PALM, RegistrationError
    from server.calibration.cell_registration import PointerRegistration
    from sim.transforms import invert

    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path)
    cell_state = ConsoleCell("", store, None)
    cell = cell_state.cell
    ik = ArmIK(
        tool_T=cell.tool0_T_palm @ se3(translation=POINTER_TIP_IN_PALM),
        config=IKConfig(restarts=30),
    )
    posture = [np.zeros(7)]
    session = PointerRegistration(cell_state, lambda: posture[0])
    down = np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]])  # pointer (palm +y) down
    recorded = 0
    for corner in CORNERS:
        world = REGISTERED @ np.append(corner, 1.0)
        result = ik.solve(invert(cell.world_T_torso) @ se3(down, world[:3]), np.zeros(7))
        if not result.reachable:
            continue
        posture[0] = np.array(result.q)
        tip = session.record(corner)
        assert np.linalg.norm(tip - world[:3]) < 2e-3
        recorded += 1
    assert recorded >= 3
    summary = session.fit()
    assert f"{recorded} points" in summary and session.appliance_points == []
    assert np.linalg.norm(cell_state.cell.world_T_appliance[:3, 3] - REGISTERED[:3, 3]) < 3e-3
    assert CellStore(store).latest_registration("default") is not None
    with pytest.raises(RegistrationError, match="at least 3 pairs"):
        session.record(CORNERS[0])
        session.fit()
    posture[0] = np.full(7, np.nan)
    with pytest.raises(RegistrationError, match="no usable joint angles"):
        session.record(CORNERS[1])
    store.close()


def test_the_cell_panel_shows_points_and_progress(app: RunningApp) -> None:
    view = app.console.cell_view
    holder = take_control(app.client)
    with acting_as(holder["X-Atconsole-Control"]):
        _panel_steps(view)
    app.client.delete("/api/control", headers=holder)
    with pytest.raises(ControlError, match="take control first"):
        view.record_pointer(np.array(CORNERS[0]))  # nobody's action


def _panel_steps(view) -> None:
    view.clear_pointer()
    view.record_pointer(np.array(CORNERS[0]))
    assert view.panel.points.content.startswith("1 points")
    assert "reachable" in view.panel.progress.content
    with pytest.raises(ValueError, match="at least 3 pairs"):
        view.fit_pointer()
    view.clear_pointer()
    assert view.panel.points.content == "No points recorded."


def test_the_cell_setting_names_another_cell_file(tmp_path: Path) -> None:
    source = asset_path("cell", "default_cell.yaml")
    text = source.read_text().replace("torso_angle: 0.0", "torso_angle: 0.3")
    text = text.replace("name: default", "name: bench-2").replace("../", f"{source.parent.parent}/")
    (tmp_path / "cell.yaml").write_text(text)
    store = Store(f"sqlite:///{tmp_path / 'db.sqlite'}", tmp_path)
    cell = ConsoleCell(str(tmp_path / "cell.yaml"), store, None).cell
    assert cell.name == "bench-2" and cell.torso_angle == 0.3
    # The torso link turned by 0.3 rad about the base's z.
    base_T_torso = np.linalg.inv(cell.world_T_robot_base) @ cell.world_T_torso
    assert base_T_torso[:2, 0] == pytest.approx([np.cos(0.3), np.sin(0.3)])
    store.close()


def test_serve_refuses_a_bad_cell_file_before_starting(tmp_path: Path) -> None:
    import os
    import subprocess
    import sys

    (tmp_path / "cell.yaml").write_text("schema: atconsole.cell\nversion: 2\n")
    env = os.environ | {
        "ATCONSOLE_CELL": str(tmp_path / "cell.yaml"),
        "ATCONSOLE_DATA_DIR": str(tmp_path),
    }
    result = subprocess.run(
        [sys.executable, "-m", "server.cli.main", "serve", "--port", "18765"],
        capture_output=True, text=True, timeout=60, env=env,
        cwd=Path(__file__).resolve().parents[2],
    )  # fmt: skip
    assert result.returncode == 2
    assert "ATCONSOLE_CELL" in result.stderr and "'appliance'" in result.stderr


def test_registration_bounds_measure_distance_and_angle() -> None:
    bounds = RegistrationBounds(0.2, 20.0)
    base = se3(Rotation.from_euler("z", -90, degrees=True).as_matrix(), [0.45, -0.2, 0.5])
    turned = se3(Rotation.from_euler("z", -65, degrees=True).as_matrix(), [0.45, 0.05, 0.5])
    shift, turn = bounds.offset(base, turned)
    assert shift == pytest.approx(0.25) and turn == pytest.approx(25.0)
    with pytest.raises(RegistrationBoundsError, match=r"0\.250 m and 25\.0 deg"):
        bounds.check(base, turned)
    bounds.check(base, base)
    near = se3(Rotation.from_euler("z", -71, degrees=True).as_matrix(), [0.45, -0.01, 0.5])
    bounds.check(base, near)  # 0.19 m, 19 deg: within


def test_a_far_registration_needs_confirm_and_none_while_teleoperation_runs(
    app: RunningApp,
) -> None:
    from tests.server.test_teleop_api import Operator

    operator = Operator(app)  # holds control, renewing its lease from a thread
    holder = operator.headers
    before = app.client.get("/api/cell").json()
    far = se3(Rotation.from_euler("z", -90, degrees=True).as_matrix(), [0.45, -0.2, 0.9])  # +0.4 m
    try:
        refused = app.client.post(
            "/api/cell/registration", json={"points": _pairs(far)}, headers=holder
        )
        assert refused.status_code == 409 and "0.400 m" in refused.text, refused.text
        assert "confirm" in refused.text
        assert app.client.get("/api/cell").json() == before
        assert operator.post("/api/teleop/start").is_success
        try:
            running = app.client.post(
                "/api/cell/registration",
                json={"points": _pairs(REGISTERED), "confirm": True},
                headers=holder,
            )
            assert running.status_code == 409 and "stop teleoperation first" in running.text
        finally:
            operator.post("/api/teleop/stop")
        assert app.client.get("/api/cell").json() == before
        operator.release()  # its lease may have lapsed while a loaded machine started the loop
        operator = Operator(app)
        holder = operator.headers
        confirmed = app.client.post(
            "/api/cell/registration", json={"points": _pairs(far), "confirm": True}, headers=holder
        )
        assert confirmed.status_code == 201, confirmed.text
        np.testing.assert_allclose(confirmed.json()["world_T_appliance"], far, atol=1e-9)
        back = app.client.post(
            "/api/cell/registration", json={"points": _pairs(REGISTERED)}, headers=holder
        )  # from the file's pose, not the last registration's: within bounds again
        assert back.status_code == 201, back.text
    finally:
        operator.release()
        assert app.console.cell_state.runner.wait_idle(JOB_TIMEOUT_S)
