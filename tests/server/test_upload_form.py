"""The upload form against a console: its default position is free, its errors name the file."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator

import numpy as np
import pytest
import trimesh

from assets import asset_path
from server.uploads.free_spot import PROBE_M, free_spot
from server.uploads.preview import check_placement
from server.uploads.staging import DISPLAY_NAME_CHARS, display_name
from sim import appliance as appliance_data
from sim.component_mesh import load_component_mesh
from sim.physics_scene import MeshBody
from sim.transforms import se3
from tests.server.conftest import RunningApp, app_with_sample_sets

STAGED_NAME = re.compile(r"[0-9a-f]{32}|\.part\b")  # server/uploads/staging.py's file names


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningApp]:
    yield from app_with_sample_sets(tmp_path_factory, "upload-form")


def _cube(position: tuple[float, float, float]) -> MeshBody:
    mesh = trimesh.creation.box((PROBE_M,) * 3)
    return MeshBody(np.asarray(mesh.vertices), np.asarray(mesh.faces), se3(None, position))


def _fields(position: list[float]) -> str:
    return json.dumps(
        {"name": "probe cube", "units": "m", "mass": 0.2, "position": position,
         "extraction_direction": [0.0, 0.0, 1.0]}
    )  # fmt: skip


def test_the_free_spot_clears_the_housing_and_the_shipped_parts() -> None:
    microwave = appliance_data.load(asset_path("appliances", "microwave", "microwave.yaml"))
    parts = []
    for c in microwave.components:
        mesh = load_component_mesh(c.mesh_path)
        parts.append((c.name, MeshBody(mesh.vertices, mesh.faces, c.appliance_T_object)))
    spot = free_spot(microwave.panels, parts)
    check = check_placement(_cube(spot), microwave.panels, parts)
    assert check.fits and check.gap_m is not None and check.gap_m > 0.01, check
    assert not check_placement(_cube((0.14, 0.0, 0.20)), microwave.panels, parts).fits  # the old
    assert check_placement(_cube(free_spot(microwave.panels, [])), microwave.panels, []).fits
    taken = free_spot(microwave.panels, [*parts, ("cube", _cube(spot))])
    assert check_placement(_cube(taken), microwave.panels, [*parts, ("cube", _cube(spot))]).fits


def test_the_form_defaults_to_a_position_the_preview_finds_free(app: RunningApp) -> None:
    page = app.client.get("/upload").text
    position = [float(re.search(rf'name="pos_{a}" value="([^"]+)"', page)[1]) for a in "xyz"]
    cube = trimesh.creation.box((PROBE_M,) * 3).export(file_type="stl")
    preview = app.client.post(
        "/api/components/preview",
        files={"mesh": ("cube.stl", cube, "application/octet-stream")},
        data={"fields": _fields(position)},
    )
    assert preview.status_code == 200, preview.text
    assert preview.json()["fits"] and preview.json()["overlaps"] == [], preview.json()
    app.console.scene.appliance_view.clear_preview()


@pytest.mark.parametrize(
    ("mesh", "message"),
    [
        pytest.param(
            trimesh.creation.box((50.0, 40.0, 30.0)).export(file_type="stl"),
            r"my_part\.stl has largest extent .*check the units",
            id="units",
        ),
        pytest.param(
            b"solid part\n  facet normal 0 0 1\n  junk\nendsolid", r"my_part\.stl", id="parse"
        ),
        pytest.param(b"", r"my_part\.stl is empty", id="empty"),
    ],
)
def test_mesh_errors_name_the_users_file(app: RunningApp, mesh: bytes, message: str) -> None:
    response = app.client.post(
        "/api/components",
        files={"mesh": ("C:\\fakepath\\my_part.stl", mesh, "application/octet-stream")},
        data={"fields": _fields([0.0, 0.0, 0.5])},
    )
    detail = response.json()["detail"]
    assert 400 <= response.status_code < 500 and re.search(message, detail), detail
    assert not STAGED_NAME.search(detail) and "fakepath" not in detail, detail


def test_display_names_are_one_printable_line() -> None:
    assert display_name("../../etc/my\u202epart\n.stl") == "mypart.stl"
    assert display_name(None) == display_name("  ") == "the mesh file"
    assert len(display_name("x" * 500 + ".stl")) == DISPLAY_NAME_CHARS
