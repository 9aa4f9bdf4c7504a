"""The HTTP API end to end: components and the upload, jobs, the lock, trials, pages, restart."""

from __future__ import annotations

import csv
import io
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING, Any

import httpx
import numpy as np
import pytest
import trimesh
from fastapi.testclient import TestClient

from server.storage.base import MESH_DIR
from server.storage.trials import CSV_COLUMNS

if TYPE_CHECKING:
    from tests.server.conftest import RunningApp

BOX_EXTENTS_M = (0.05, 0.04, 0.03)
FREE_POSITION_M = [0.0, 0.0, 0.5]  # above the housing, clear of the shipped components
BOX_COM_M = [0.01, -0.005, 0.0]  # inside the box, off its centre
UNKNOWN_ID = 987_654
pytestmark = pytest.mark.both_backends


def box_stl(extents: tuple[float, float, float] = BOX_EXTENTS_M) -> bytes:
    return trimesh.creation.box(extents).export(file_type="stl")


def fields_json(**overrides: Any) -> str:
    values: dict[str, Any] = {
        "name": "relay box",
        "units": "m",
        "mass": 0.2,
        "position": FREE_POSITION_M,
        "extraction_direction": [0.0, 0.0, 1.0],
    }
    values.update(overrides)
    return json.dumps(values)


def post_upload(
    client: TestClient, mesh: bytes | None, fields: str | None, filename: str = "part.stl"
) -> httpx.Response:
    files = {"mesh": (filename, mesh, "application/octet-stream")} if mesh is not None else None
    data = {"fields": fields} if fields is not None else None
    return client.post("/api/components", files=files, data=data)


def detail_text(response: httpx.Response) -> str:
    detail = response.json()["detail"]
    return detail if isinstance(detail, str) else json.dumps(detail)


@dataclass(frozen=True)
class StoredState:
    component_ids: tuple[int, ...]
    staged_uploads: tuple[str, ...]
    mesh_files: tuple[str, ...]


def stored_state(app: RunningApp) -> StoredState:
    data_dir = app.settings.data_dir

    def names(folder: Path) -> tuple[str, ...]:
        return tuple(sorted(p.name for p in folder.iterdir())) if folder.is_dir() else ()

    return StoredState(
        component_ids=tuple(c["id"] for c in app.client.get("/api/components").json()),
        staged_uploads=names(data_dir / "uploads"),
        mesh_files=names(data_dir / MESH_DIR),
    )


@dataclass(frozen=True)
class Uploaded:
    """The two accepted uploads: a box in m and the same box in mm."""

    box: dict[str, Any]
    box_mm: dict[str, Any]
    before: StoredState


@pytest.fixture
def app(running_app: RunningApp) -> RunningApp:
    return running_app


@pytest.fixture
def client(running_app: RunningApp) -> TestClient:
    return running_app.client


@pytest.fixture(scope="module")
def uploaded(running_app: RunningApp) -> Uploaded:
    before = stored_state(running_app)
    client = running_app.client
    box = post_upload(client, box_stl(), fields_json(name="relay box", com=BOX_COM_M))
    assert box.status_code == 202, box.text
    running_app.wait_idle()
    box_mm = post_upload(
        client,
        box_stl(tuple(1000 * e for e in BOX_EXTENTS_M)),
        fields_json(name="relay box mm", units="mm", position=[0.0, 0.0, 0.9], rpy_deg=[0, 0, 90]),
    )
    assert box_mm.status_code == 202, box_mm.text
    running_app.wait_idle()
    return Uploaded(box.json(), box_mm.json(), before)


def components_with_ats(client: TestClient) -> list[tuple[dict[str, Any], list[dict[str, Any]]]]:
    out = []
    for component in client.get("/api/components").json():
        ats = client.get(f"/api/components/{component['id']}/ats").json()
        if ats:
            out.append((component, ats))
    return out


def two_ats_of_different_components(client: TestClient) -> tuple[dict, dict, dict, dict]:
    found = components_with_ats(client)
    assert len(found) >= 2, "need two components with ATs"
    (c1, ats1), (c2, ats2) = found[-1], found[0]
    return c1, ats1[0], c2, ats2[-1]


# --- components --------------------------------------------------------------------------------
def test_shipped_components_are_listed_with_their_ats(client: TestClient) -> None:
    components = client.get("/api/components").json()
    shipped = [c for c in components if c["source"] == "shipped"]
    assert [c["name"] for c in shipped] == ["A", "B", "C"]
    for component in shipped:
        one = client.get(f"/api/components/{component['id']}")
        assert one.status_code == 200 and one.json() == component
        assert len(component["appliance_T_object"]) == 4
        ats = client.get(f"/api/components/{component['id']}/ats").json()
        assert [a["rank"] for a in ats] == sorted(a["rank"] for a in ats)
        assert all(a["component_id"] == component["id"] for a in ats)
        order = [
            (not a["validation"]["extracted"], -a["validation"]["directions_held"], a["d_h"])
            for a in ats
        ]
        assert order == sorted(order)  # grasps that hold first, then by directions, then d_h
    assert sum(len(client.get(f"/api/components/{c['id']}/ats").json()) for c in shipped) > 0


def test_unknown_component_is_404(client: TestClient) -> None:
    for path in (f"/api/components/{UNKNOWN_ID}", f"/api/components/{UNKNOWN_ID}/ats"):
        response = client.get(path)
        assert response.status_code == 404
        assert str(UNKNOWN_ID) in detail_text(response)


# --- the upload --------------------------------------------------------------------------------
def test_accepted_upload_runs_its_job_and_lists_its_ats(
    app: RunningApp, client: TestClient, uploaded: Uploaded
) -> None:
    for body, name in ((uploaded.box, "relay box"), (uploaded.box_mm, "relay box mm")):
        component = body["component"]
        assert component["name"] == name and component["source"] == "upload"
        job = body["job"]
        assert job["id"] == body["job_id"] and job["component_id"] == component["id"]
        assert job["status"] == "queued"
        fetched = client.get(f"/api/components/{component['id']}").json()
        assert component["ats_stale_since"] == []  # it has no AT set yet
        # Its set may have been generated before the second upload was stored (then stale).
        assert fetched | {"ats_stale_since": []} == component
        job = client.get(f"/api/jobs/{body['job_id']}").json()
        assert job["status"] == "done", job["message"]
        assert job["trials_done"] == job["trials_total"] == app.settings.generation_trials
        ats = client.get(f"/api/components/{component['id']}/ats").json()
        assert job["ats_count"] == len(ats)
        assert all(a["component_id"] == component["id"] for a in ats)
    assert client.get(f"/api/components/{uploaded.box['component']['id']}/ats").json()
    pose = np.asarray(uploaded.box["component"]["appliance_T_object"])
    assert pose[:3, 3].tolist() == pytest.approx(FREE_POSITION_M)
    assert uploaded.box["component"]["com_object"] == pytest.approx(BOX_COM_M)
    pose_mm = np.asarray(uploaded.box_mm["component"]["appliance_T_object"])
    assert pose_mm[:3, :3] == pytest.approx(np.array([[0, -1, 0], [1, 0, 0], [0, 0, 1]]), abs=1e-9)
    assert uploaded.box_mm["component"]["com_object"] == pytest.approx([0, 0, 0], abs=1e-9)
    after = stored_state(app)
    ids = (uploaded.box["component"]["id"], uploaded.box_mm["component"]["id"])
    assert after.component_ids[: len(uploaded.before.component_ids) + 2] == (
        uploaded.before.component_ids + ids
    )
    assert after.staged_uploads == ()
    assert len(set(after.mesh_files) - set(uploaded.before.mesh_files)) == 2


def test_ats_generated_before_an_upload_are_marked_stale(
    app: RunningApp, client: TestClient, uploaded: Uploaded
) -> None:
    """The shipped parts' sets were generated without the uploaded boxes as obstacles: the API
    and the console's Ghosts panel say so; the last upload's own set saw every part."""
    names = ["relay box", "relay box mm"]
    by_name = {c["name"]: c for c in client.get("/api/components").json()}
    assert by_name["A"]["ats_stale_since"] == names
    assert by_name["relay box mm"]["ats_stale_since"] == []
    app.console.targets.select_component("A")
    note = app.console.targets.shown("A").note  # under the verdict in every console showing A
    assert "**Stale:** generated before relay box, relay box mm were added" in note


def _obj(text: str) -> bytes:
    return text.encode()


NAN_OBJ = _obj(
    "v 0 0 0\nv 0.05 0 0\nv nan 0.05 0\nv 0 0 0.05\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n"
)
BAD_FACES_OBJ = _obj("v 0 0 0\nv 0.05 0 0\nv 0 0.05 0\nf 1 2 9\nf 1 2 3\nf 1 3 2\nf 2 3 1\n")
PNG = b"\x89PNG\r\n\x1a\n" + bytes(range(256)) * 8
RANDOM_BYTES = np.random.default_rng(7).bytes(3000)

REJECTIONS = [
    # (id, mesh bytes (None: no mesh part), file name, fields (None: no part), status, message)
    ("fields-not-json", box_stl(), "p.stl", "{name: 'x'", 422, r"'fields' is not valid JSON"),
    ("fields-not-object", box_stl(), "p.stl", "[1, 2]", 422, r"invalid upload fields"),
    ("name-pattern", box_stl(), "p.stl", fields_json(name="../etc"), 422, r"name: .*letters"),
    ("name-empty", box_stl(), "p.stl", fields_json(name="  "), 422, r"name: .*1-64 characters"),
    ("mass-zero", box_stl(), "p.stl", fields_json(mass=0), 422, r"mass: .*finite number in"),
    ("mass-negative", box_stl(), "p.stl", fields_json(mass=-1), 422, r"mass: .*\(0, 50\] kg"),
    ("mass-nan", box_stl(), "p.stl", fields_json(mass=math.nan), 422, r"mass: .*finite"),
    ("units", box_stl(), "p.stl", fields_json(units="furlong"), 422, r"units: .*accepted units"),
    (
        "zero-direction",
        box_stl(),
        "p.stl",
        fields_json(extraction_direction=[0, 0, 0]),
        422,
        r"extraction_direction must be a non-zero vector",
    ),
    ("position-range", box_stl(), "p.stl", fields_json(position=[5, 0, 0]), 422, r"within 2 m"),
    ("com-length", box_stl(), "p.stl", fields_json(com=[0, 0]), 422, r"com: .*at least 3"),
    (
        "com-outside-mesh",
        box_stl(),
        "p.stl",
        fields_json(com=[0.2, 0.0, 0.0]),
        422,
        r"com lies outside the mesh's bounding box",
    ),
    ("empty-file", b"", "p.stl", fields_json(), 422, r"p\.stl is empty"),
    ("png-named-stl", PNG, "part.stl", fields_json(), 415, r"unrecognised mesh format.*STL"),
    ("random-named-stl", RANDOM_BYTES, "p.stl", fields_json(), 415, r"file name is not trusted"),
    (
        "wrong-units",
        box_stl((50.0, 40.0, 30.0)),
        "p.stl",
        fields_json(units="m"),
        422,
        r"mesh refused: .*check the units",
    ),
    ("nan-vertices", NAN_OBJ, "p.obj", fields_json(), 422, r"mesh refused: .*non-finite"),
    ("face-indices", BAD_FACES_OBJ, "p.obj", fields_json(), 422, r"refused: .*(outside|parse)"),
    ("no-mesh-part", None, "", fields_json(), 422, r'"mesh".*Field required'),
    ("no-fields-part", box_stl(), "p.stl", None, 422, r'"fields".*Field required'),
]


@pytest.mark.parametrize(
    ("mesh", "filename", "fields", "status", "message"),
    [pytest.param(*case[1:], id=case[0]) for case in REJECTIONS],
)
def test_upload_rejections_say_what_is_wrong_and_store_nothing(
    app: RunningApp,
    client: TestClient,
    mesh: bytes | None,
    filename: str,
    fields: str | None,
    status: int,
    message: str,
) -> None:
    before = stored_state(app)
    response = post_upload(client, mesh, fields, filename)
    assert response.status_code == status, response.text
    assert re.search(message, detail_text(response)), detail_text(response)
    assert stored_state(app) == before


def test_preview_checks_the_placement_and_stores_nothing(
    app: RunningApp, client: TestClient
) -> None:
    before = stored_state(app)
    files = {"mesh": ("part.stl", box_stl(), "application/octet-stream")}
    wall = client.post(
        "/api/components/preview",
        files=files,
        data={"fields": fields_json(position=[0.14, -0.19, 0.2])},
    )
    assert wall.status_code == 200, wall.text
    body = wall.json()
    assert not body["fits"] and "panel casing_front" in body["overlaps"]
    assert body["message"].startswith("overlaps") and body["gap_mm"] == 0.0
    free = client.post("/api/components/preview", files=files, data={"fields": fields_json()})
    assert free.json()["fits"] and free.json()["message"].startswith("fits:")
    assert "/upload/preview" in app.console.viser.scene._handle_from_node_name
    assert stored_state(app) == before
    bad_fields = client.post(
        "/api/components/preview", files=files, data={"fields": fields_json(mass=-1)}
    )
    assert bad_fields.status_code == 422 and "mass" in detail_text(bad_fields)
    not_a_mesh = client.post(
        "/api/components/preview",
        files={"mesh": ("part.stl", b"\x89PNG\r\n\x1a\n" + b"\0" * 200, "image/png")},
        data={"fields": fields_json()},
    )
    assert not_a_mesh.status_code in (415, 422) and "mesh" in detail_text(not_a_mesh).lower()
    assert stored_state(app) == before
    app.console.scene.appliance_view.clear_preview()


@pytest.mark.parametrize(
    "size_mb",
    [pytest.param(1.1, id="file-over-limit"), pytest.param(3.0, id="body-over-limit")],
)
def test_oversized_upload_is_413_and_the_server_keeps_serving(
    app: RunningApp, client: TestClient, size_mb: float
) -> None:
    before = stored_state(app)
    data = np.random.default_rng(1).bytes(int(size_mb * 1024 * 1024))
    response = post_upload(client, data, fields_json(), "big.stl")
    assert response.status_code == 413, response.text
    assert re.search(r"limit|at most", detail_text(response))
    assert stored_state(app) == before
    assert client.get("/api/health").json()["status"] == "ok"
    assert client.get("/api/components").status_code == 200


# --- jobs --------------------------------------------------------------------------------------
def test_jobs_list_and_one_with_its_ats_count(client: TestClient) -> None:
    jobs = client.get("/api/jobs").json()
    components = {c["id"]: c for c in client.get("/api/components").json()}
    shipped_ids = {i for i, c in components.items() if c["source"] == "shipped"}
    assert shipped_ids <= {j["component_id"] for j in jobs}
    assert [j["id"] for j in jobs] == sorted((j["id"] for j in jobs), reverse=True)
    assert len(client.get("/api/jobs", params={"limit": 1}).json()) == 1
    paged, params = [], {"limit": 2}  # a page at a time: ?before=<last id of the previous page>
    while page := client.get("/api/jobs", params=params).json():
        paged += page
        params["before"] = page[-1]["id"]
    assert [j["id"] for j in paged] == [j["id"] for j in jobs]
    one_component = jobs[0]["component_id"]
    assert {
        j["component_id"]
        for j in client.get("/api/jobs", params={"component_id": one_component}).json()
    } == {one_component}
    for job in jobs:
        one = client.get(f"/api/jobs/{job['id']}").json()
        assert one["status"] == "done"
        assert one["ats_count"] == len(
            client.get(f"/api/components/{job['component_id']}/ats").json()
        )
        assert one["finished_at"] is not None and job["ats_count"] is None
    response = client.get(f"/api/jobs/{UNKNOWN_ID}")
    assert response.status_code == 404 and str(UNKNOWN_ID) in detail_text(response)


# --- the lock ----------------------------------------------------------------------------------
def test_lock_an_at_then_another_then_unlock(
    app: RunningApp, client: TestClient, uploaded: Uploaded
) -> None:
    c1, at1, c2, at2 = two_ats_of_different_components(client)
    released = client.delete("/api/lock").json()
    assert released["at_id"] is None and released["at"] is None
    assert app.console.scene.locked is None

    missing = client.put("/api/lock", json={"at_id": UNKNOWN_ID})
    assert missing.status_code == 404 and str(UNKNOWN_ID) in detail_text(missing)
    assert client.get("/api/lock").json()["at_id"] is None
    assert client.put("/api/lock", json={"by": "x"}).status_code == 422

    for component, at in ((c1, at1), (c2, at2)):
        locked = client.put(
            "/api/lock", json={"at_id": at["id"], "by": "tester", "confirm_unreachable": True}
        )
        assert locked.status_code == 200
        body = locked.json()
        assert body["at_id"] == at["id"] and body["at_key"] == at["key"]
        assert body["component_id"] == component["id"] and body["locked_by"] == "tester"
        assert body["locked_at"] is not None and body["at"] == at
        assert client.get("/api/lock").json() == body
        assert app.console.scene.locked == at["key"]
        assert app.console.targets.selected_component == component["name"]
        assert client.get("/api/health").json()["selected"] == component["name"]

    unlocked = client.delete("/api/lock").json()
    assert unlocked["at_id"] is None and unlocked["locked_at"] is None
    assert client.get("/api/lock").json() == unlocked
    assert app.console.scene.locked is None


# --- trials ------------------------------------------------------------------------------------
def test_trials_need_a_lock_or_an_at_id(client: TestClient, uploaded: Uploaded) -> None:
    _, at1, _, at2 = two_ats_of_different_components(client)
    client.delete("/api/lock")
    refused = client.post("/api/trials", json={"success": True})
    assert refused.status_code == 409 and "no AT is locked" in detail_text(refused)

    client.put("/api/lock", json={"at_id": at1["id"], "confirm_unreachable": True})
    against_lock = client.post("/api/trials", json={"success": True, "note": "clean pull"})
    assert against_lock.status_code == 201
    assert against_lock.json()["at_id"] == at1["id"] and against_lock.json()["success"] is True
    assert against_lock.json()["note"] == "clean pull"

    explicit = client.post("/api/trials", json={"success": False, "at_id": at2["id"]})
    assert explicit.status_code == 201 and explicit.json()["at_id"] == at2["id"]

    unknown = client.post("/api/trials", json={"success": True, "at_id": UNKNOWN_ID})
    assert unknown.status_code == 404 and str(UNKNOWN_ID) in detail_text(unknown)
    too_long = client.post("/api/trials", json={"success": True, "note": "x" * 2001})
    assert too_long.status_code == 422
    client.delete("/api/lock")


def _rates(client: TestClient, **params: int) -> tuple[dict[int, tuple[int, int]], dict]:
    body = client.get("/api/trials/rates", params=params).json()
    per_at = {r["at_id"]: (r["count"], r["successes"]) for r in body["per_at"]}
    for r in body["per_at"]:
        assert r["rate"] == pytest.approx(r["successes"] / r["count"])
    return per_at, body["per_quality"]


def test_rates_count_what_was_posted(client: TestClient, uploaded: Uploaded) -> None:
    c1, at1, _, at2 = two_ats_of_different_components(client)
    per_at_before, per_quality_before = _rates(client)
    outcomes = [(at1, True), (at1, True), (at1, False), (at2, False)]
    for at, success in outcomes:
        posted = client.post("/api/trials", json={"success": success, "at_id": at["id"]})
        assert posted.status_code == 201
    per_at, per_quality = _rates(client)

    for at in (at1, at2):
        mine = [s for a, s in outcomes if a is at]
        count0, successes0 = per_at_before.get(at["id"], (0, 0))
        assert per_at[at["id"]] == (count0 + len(mine), successes0 + sum(mine))
    expected: dict[str, tuple[int, int]] = {}
    for at, success in outcomes:
        n, s = expected.get(at["quality"], (0, 0))
        expected[at["quality"]] = (n + 1, s + success)
    for level, row in per_quality.items():
        before = per_quality_before.get(level, {"count": 0, "successes": 0})
        added = expected.get(level, (0, 0))
        assert (row["count"], row["successes"]) == (
            before["count"] + added[0],
            before["successes"] + added[1],
        )
        if row["count"] == 0:
            assert row["rate"] is None
        else:
            assert row["rate"] == pytest.approx(row["successes"] / row["count"])

    only_c1, _ = _rates(client, component_id=c1["id"])
    c1_at_ids = {a["id"] for a in client.get(f"/api/components/{c1['id']}/ats").json()}
    assert at1["id"] in only_c1 and set(only_c1) <= c1_at_ids


def test_trials_csv_parses_and_matches_the_trials(
    app: RunningApp, client: TestClient, uploaded: Uploaded
) -> None:
    c1, at1, _, at2 = two_ats_of_different_components(client)
    note = 'pulled, then "slipped"\nsecond line'
    posted = client.post("/api/trials", json={"success": False, "at_id": at1["id"], "note": note})
    client.post("/api/trials", json={"success": True, "at_id": at2["id"]})

    response = client.get("/api/trials.csv")
    assert response.status_code == 200
    assert response.headers["content-type"].startswith("text/csv")
    assert "attachment" in response.headers["content-disposition"]
    reader = csv.DictReader(io.StringIO(response.text))
    assert tuple(reader.fieldnames or ()) == CSV_COLUMNS
    rows = list(reader)
    trials = app.console.store.list_extraction_trials()
    assert [int(r["trial_id"]) for r in rows] == [t.id for t in trials]
    for row, trial in zip(rows, trials, strict=True):
        assert int(row["at_id"]) == trial.at_id
        assert row["success"] == ("1" if trial.success else "0")
        assert row["note"] == trial.note
    mine = next(r for r in rows if int(r["trial_id"]) == posted.json()["id"])
    assert mine["note"] == note and mine["component"] == c1["name"]
    assert mine["at_key"] == at1["key"] and mine["quality"] == at1["quality"]
    assert float(mine["d_h"]) == pytest.approx(at1["d_h"])

    only_c1 = list(csv.DictReader(io.StringIO(client.get(
        "/api/trials.csv", params={"component_id": c1["id"]}
    ).text)))  # fmt: skip
    assert only_c1 and {int(r["component_id"]) for r in only_c1} == {c1["id"]}


def test_trials_are_listed_newest_first_a_page_at_a_time(
    app: RunningApp, client: TestClient, uploaded: Uploaded
) -> None:
    _, at1, _, at2 = two_ats_of_different_components(client)
    for k in range(5):
        posted = client.post("/api/trials", json={"success": k % 2 == 0, "at_id": at1["id"]})
        assert posted.status_code == 201
    client.post("/api/trials", json={"success": True, "at_id": at2["id"], "note": "other"})
    every = [t.id for t in app.console.store.list_extraction_trials()][::-1]
    seen, params, pages = [], {"limit": 2}, 0
    while True:
        page = client.get("/api/trials", params=params).json()
        seen += [t["id"] for t in page["trials"]]
        pages += 1
        if page["next_before"] is None:
            break
        assert len(page["trials"]) == 2 and page["next_before"] == page["trials"][-1]["id"]
        params["before"] = page["next_before"]
    assert seen == every and pages >= len(every) // 2
    of_at1 = client.get("/api/trials", params={"at_id": at1["id"], "limit": 3}).json()
    assert [t["at_id"] for t in of_at1["trials"]] == [at1["id"]] * 3
    newest = of_at1["trials"][0]
    assert newest["at_key"] == at1["key"] and newest["quality"] == at1["quality"]
    assert newest["success"] is True and newest["id"] < every[0]  # the at2 trial came after
    bad = client.get("/api/trials", params={"limit": 0})
    assert bad.status_code == 422
    assert client.get("/api/trials", params={"before": 2**63}).status_code == 422


# --- pages -------------------------------------------------------------------------------------
def test_pages_and_health(app: RunningApp, client: TestClient) -> None:
    index = client.get("/", follow_redirects=False)
    assert index.status_code in (302, 307) and index.headers["location"] == "/viewer/"
    viewer = client.get("/viewer", follow_redirects=False)
    assert viewer.status_code in (302, 307) and viewer.headers["location"] == "/viewer/"
    page = client.get("/viewer/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert "<!doctype html>" in page.text.lower() and "<script" in page.text
    head = page.text.split("</head>")[0]
    for script in ("safety-bar.js", "status-strip.js"):  # the E-STOP and enable, the strip
        assert f'<script src="/console/{script}" defer></script>' in head
    strip = client.get("/console/status-strip.js")
    assert strip.status_code == 200 and strip.headers["content-type"].startswith("text/javascript")
    bar = client.get("/console/safety-bar.js")
    assert bar.status_code == 200 and bar.headers["content-type"].startswith("text/javascript")
    assert "atconsole-estop" in bar.text and "/api/teleop/deadman" in bar.text

    upload = client.get("/upload")
    assert upload.status_code == 200 and upload.headers["content-type"].startswith("text/html")
    assert '<form id="upload">' in upload.text and 'name="mesh"' in upload.text
    assert "{{MAX_MB}}" not in upload.text and "at most 1 MB" in upload.text

    health = client.get("/api/health").json()
    assert health["status"] == "ok" and health["robot_updates"] > 0
    assert health["selected"] == app.console.targets.selected_component


# --- restart -----------------------------------------------------------------------------------
def test_restart_keeps_components_ats_and_lock(app: RunningApp, uploaded: Uploaded) -> None:
    app.wait_idle()
    client = app.client
    component, at, _, _ = two_ats_of_different_components(client)
    assert component["source"] == "upload"  # not the component shown first on startup
    lock = client.put(
        "/api/lock", json={"at_id": at["id"], "by": "before restart", "confirm_unreachable": True}
    ).json()
    components = client.get("/api/components").json()
    ats = {c["id"]: client.get(f"/api/components/{c['id']}/ats").json() for c in components}
    jobs = client.get("/api/jobs").json()

    app.restart()
    client = app.client
    assert client.get("/api/components").json() == components
    assert {c: client.get(f"/api/components/{c}/ats").json() for c in ats} == ats
    assert client.get("/api/lock").json() == lock
    assert client.get("/api/jobs").json() == jobs  # nothing regenerated
    assert app.console.jobs.wait_idle(timeout=0)
    assert app.console.scene.locked == at["key"]
    assert app.console.targets.selected_component == component["name"]
    client.delete("/api/lock")


def test_trials_panel_records_against_the_lock_and_shows_table_one(
    app: RunningApp, client: TestClient
) -> None:
    console = app.console
    _, ats = components_with_ats(client)[0]
    client.delete("/api/lock")
    scene = console.scene

    def press(button, note: str) -> None:  # the panel's button, as a browser click runs it
        scene.trial_note.value = note
        for callback in button._impl.update_cb:
            callback(SimpleNamespace(client=None, target=button))

    press(scene.success_button, "no lock")  # refused: nothing recorded
    before = client.get("/api/trials/rates").json()
    confirmed = {"at_id": ats[0]["id"], "confirm_unreachable": True}
    assert client.put("/api/lock", json=confirmed).status_code == 200
    press(scene.success_button, "slid out cleanly")
    press(scene.failure_button, "slipped")
    assert scene.trial_note.value == ""  # cleared after each record
    after = client.get("/api/trials/rates").json()
    level = ats[0]["quality"]
    assert after["per_quality"][level]["count"] == before["per_quality"][level]["count"] + 2
    assert after["per_quality"][level]["successes"] == before["per_quality"][level]["successes"] + 1
    table = console.scene.rates_markdown.content
    assert f"| {ats[0]['key']} | {level} |" in table
    assert f"| {level} | {after['per_quality'][level]['count']} |" in table


def test_an_upload_replacing_a_shipped_component_is_shown_after_restart(app: RunningApp) -> None:
    shipped_pose = app.console.scene.vis_T_object("B")
    response = post_upload(app.client, box_stl(), fields_json(name="B"), "new-b.stl")
    assert response.status_code == 202, response.text
    app.wait_idle()
    replaced_pose = app.console.scene.vis_T_object("B")
    assert not np.allclose(replaced_pose, shipped_pose)  # the upload is where it was placed
    app.restart()
    assert np.allclose(app.console.scene.vis_T_object("B"), replaced_pose)
    assert app.console.targets.component_by_name("B").source == "upload"
