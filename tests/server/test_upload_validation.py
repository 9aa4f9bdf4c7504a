"""Upload hardening: format sniffing, the limited mesh parser, form fields, the body-size cap."""

from __future__ import annotations

from pathlib import Path

import pytest
import trimesh
from fastapi import FastAPI, Request
from fastapi.testclient import TestClient
from pydantic import ValidationError

from server.uploads.form import ComponentUpload
from server.uploads.mesh_probe import MeshProbeError, probe_mesh
from server.uploads.mesh_sniff import sniff_mesh_format
from server.web.body_limit import BodySizeLimit


@pytest.mark.parametrize("fmt", ["stl", "obj", "ply", "glb"])
def test_format_is_sniffed_from_content(tmp_path: Path, fmt: str) -> None:
    path = tmp_path / f"part.{fmt}"
    trimesh.creation.box((0.05, 0.04, 0.03)).export(path)
    data = path.read_bytes()
    assert sniff_mesh_format(data[:4096], len(data)) == fmt


def test_ascii_stl_and_unknown_content(tmp_path: Path) -> None:
    path = tmp_path / "part.stl"
    trimesh.creation.box((0.05, 0.04, 0.03)).export(path, file_type="stl_ascii")
    data = path.read_bytes()
    assert sniff_mesh_format(data[:4096], len(data)) == "stl"
    assert sniff_mesh_format(b"%PDF-1.7 not a mesh", 19) is None
    assert sniff_mesh_format(b"\x89PNG\r\n\x1a\n" + b"\x00" * 100, 108) is None


def test_probe_accepts_a_good_mesh_and_reports_it(tmp_path: Path) -> None:
    path = tmp_path / "part.stl"
    trimesh.creation.box((0.05, 0.04, 0.03)).export(path)
    summary = probe_mesh(path, "m")
    assert summary.faces == 12 and summary.is_volume
    assert max(summary.extents) == pytest.approx(0.05)


@pytest.mark.parametrize(
    ("write", "units", "message"),
    [
        (lambda p: trimesh.creation.box((50, 40, 30)).export(p), "m", "check the units"),
        (lambda p: trimesh.creation.box((0.001, 0.001, 0.001)).export(p), "m", "accepted 2-40 cm"),
        (
            lambda p: p.write_text(
                "v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
            ),
            "m",
            "non-finite",
        ),
        (
            lambda p: p.write_text(
                "v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 9\nf 1 2 3\nf 1 3 2\nf 2 3 1\n"
            ),
            "m",
            "cannot parse|outside",
        ),
    ],
)
def test_probe_refuses_bad_meshes_with_a_reason(
    tmp_path: Path, write, units: str, message: str
) -> None:
    path = tmp_path / "part.obj"
    write(path)
    with pytest.raises(MeshProbeError, match=message):
        probe_mesh(path, units)


def test_probe_survives_a_parser_that_runs_out_of_memory(tmp_path: Path) -> None:
    # A binary STL header claiming 5 million triangles, with the bytes to match: the child hits the
    # memory cap, the caller gets a clear refusal and keeps running.
    path = tmp_path / "huge.stl"
    count = 5_000_000
    with path.open("wb") as f:
        f.write(b"\x00" * 80 + count.to_bytes(4, "little"))
        f.write(b"\x00" * (50 * count))
    with pytest.raises(MeshProbeError, match="limit 200 MB|faces|degenerate|failed"):
        probe_mesh(path, "m", cpu_s=20, memory_mb=200)


def test_form_fields_are_validated() -> None:
    ok = ComponentUpload(name="relay box", mass=0.2, units="mm", extraction_direction=[1, 0, 0])
    assert ok.name == "relay box"
    for bad, field in [
        ({"name": "../etc", "mass": 1}, "name"),
        ({"name": "x", "mass": -1}, "mass"),
        ({"name": "x", "mass": float("nan")}, "mass"),
        ({"name": "x", "mass": 1, "units": "furlong"}, "units"),
        ({"name": "x", "mass": 1, "extraction_direction": [0, 0, 0]}, "non-zero"),
        ({"name": "x", "mass": 1, "position": [5, 0, 0]}, "within 2 m"),
        ({"name": "x", "mass": 1, "com": [0, 0]}, "com"),
    ]:
        with pytest.raises(ValidationError, match=field):
            ComponentUpload(**bad)


def _echo_app(limit: int) -> TestClient:
    app = FastAPI()

    @app.post("/echo")
    async def echo(request: Request) -> dict[str, int]:
        return {"bytes": len(await request.body())}

    return TestClient(BodySizeLimit(app, limit))


def test_body_limit_refuses_declared_and_streamed_oversize() -> None:
    client = _echo_app(1000)
    assert client.post("/echo", content=b"x" * 1000).json() == {"bytes": 1000}
    response = client.post("/echo", content=b"x" * 1001)
    assert response.status_code == 413 and "limit" in response.json()["detail"]

    def chunks():  # no Content-Length: counted as it streams
        for _ in range(20):
            yield b"x" * 100

    response = client.post("/echo", content=chunks())
    assert response.status_code == 413
