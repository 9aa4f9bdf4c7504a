"""The upload form against a console: its errors name the user's file."""

from __future__ import annotations

import json
import re
from collections.abc import Iterator

import pytest
import trimesh

from server.uploads.staging import DISPLAY_NAME_CHARS, display_name
from tests.server.conftest import RunningApp, app_with_sample_sets

STAGED_NAME = re.compile(r"[0-9a-f]{32}|\.part\b")  # server/uploads/staging.py's file names


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningApp]:
    yield from app_with_sample_sets(tmp_path_factory, "upload-form")


def _fields(position: list[float]) -> str:
    return json.dumps(
        {"name": "probe cube", "units": "m", "mass": 0.2, "position": position,
         "extraction_direction": [0.0, 0.0, 1.0]}
    )  # fmt: skip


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
