"""The typed HTTP contract: every route declares its answer in the OpenAPI schema (a named model
for JSON, the media type for the rest), and what the routes answer is what they declare; a key
a service adds without a model field fails the route instead of vanishing from it."""

from __future__ import annotations

import inspect
import json
from collections.abc import Iterator
from typing import Any

import jsonschema
import pytest
from fastapi.dependencies.models import Dependant
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient

from server.core.settings import Settings
from server.web import deps
from server.web.app import ROUTE_MODULES, create_app
from tests.server.conftest import RunningApp, app_with_sample_sets, take_control

NOT_JSON = {
    ("get", "/upload"): "text/html",
    ("get", "/api/trials.csv"): "text/csv",
    ("get", "/api/demos/export.zip"): "application/zip",
}
"""The documented answers that are no JSON body: their media type."""


@pytest.fixture(scope="module")
def spec(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The app's OpenAPI document (built without starting the console)."""
    return create_app(Settings(data_dir=tmp_path_factory.mktemp("openapi"))).openapi()


@pytest.fixture(scope="module")
def app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningApp]:
    yield from app_with_sample_sets(tmp_path_factory, "openapi-contract")


def _operations(spec: dict[str, Any]) -> Iterator[tuple[str, str, str, dict[str, Any]]]:
    for path, operations in spec["paths"].items():
        for method, operation in operations.items():
            for status, response in operation["responses"].items():
                if status.startswith("2"):
                    yield method, path, status, response


def _model_ref(schema: dict[str, Any]) -> str | None:
    """The component a JSON body's schema names (itself or, for a list, its items)."""
    if schema.get("type") == "array":
        schema = schema.get("items", {})
    ref = schema.get("$ref", "")
    return ref.removeprefix("#/components/schemas/") if ref.startswith("#/") else None


def test_every_success_answer_declares_its_content(spec: dict[str, Any]) -> None:
    operations = list(_operations(spec))
    assert len(operations) >= 40, "the API's routes are missing from the schema"
    undeclared = []
    for method, path, status, response in operations:
        content = response.get("content") or {}
        expected = NOT_JSON.get((method, path))
        if expected is not None:
            if list(content) != [expected] or not response.get("description"):
                undeclared.append(f"{method.upper()} {path} {status}: not only {expected}")
            continue
        schema = content.get("application/json", {}).get("schema", {})
        if _model_ref(schema) is None:
            undeclared.append(f"{method.upper()} {path} {status}: {json.dumps(schema)[:80]}")
    assert not undeclared, "answers without a model:\n" + "\n".join(undeclared)


def test_every_body_model_names_its_fields_and_allows_no_others(spec: dict[str, Any]) -> None:
    schemas = spec["components"]["schemas"]
    models = {_model_ref(r["content"]["application/json"]["schema"])
              for m, p, _, r in _operations(spec) if (m, p) not in NOT_JSON}  # fmt: skip
    loose = [
        name
        for name in sorted(m for m in models if m)
        if not schemas[name].get("properties")
        or schemas[name].get("additionalProperties") is not False
    ]
    assert not loose, f"body models without named fields or open to other keys: {loose}"


def _validate(spec: dict[str, Any], method: str, path: str, status: int, body: Any) -> None:
    schema = spec["paths"][path][method]["responses"][str(status)]["content"]
    document = {**schema["application/json"]["schema"], "components": spec["components"]}
    jsonschema.Draft202012Validator(document).validate(body)


def _call(client: TestClient, method: str, url: str, **kwargs: Any) -> Any:
    answer = client.request(method.upper(), url, **kwargs)
    assert answer.status_code < 300, f"{method.upper()} {url}: {answer.status_code} {answer.text}"
    return answer


def test_answers_match_their_declared_schema(app: RunningApp, spec: dict[str, Any]) -> None:
    """Representative routes of every family, answered as declared (no undeclared key, every
    required one, the declared types)."""
    client = app.client
    components = _call(client, "get", "/api/components").json()
    component = next(c for c in components if c["name"] == "A")
    at = _call(client, "get", f"/api/components/{component['id']}/ats").json()[0]
    _call(client, "put", "/api/lock", json={"at_id": at["id"], "confirm_unreachable": True})
    _call(client, "post", "/api/trials", json={"success": True, "note": "contract"})
    holder = take_control(client, "contract")
    calls = [
        ("get", "/api/components", "/api/components", {}),
        ("get", "/api/components/{component_id}", f"/api/components/{component['id']}", {}),
        ("get", "/api/components/{component_id}/ats", f"/api/components/{component['id']}/ats",
         {}),
        ("get", "/api/jobs", "/api/jobs", {}),
        ("get", "/api/lock", "/api/lock", {}),
        ("get", "/api/trials", "/api/trials", {}),
        ("get", "/api/trials/rates", "/api/trials/rates", {}),
        ("get", "/api/teleop", "/api/teleop", {}),
        ("get", "/api/control", "/api/control", {"headers": holder}),
        ("post", "/api/control/renew", "/api/control/renew", {"headers": holder, "json": {}}),
        ("get", "/api/control/latch", "/api/control/latch", {}),
        ("post", "/api/teleop/estop", "/api/teleop/estop", {}),
        ("get", "/api/calibration/fingers", "/api/calibration/fingers", {}),
        ("get", "/api/cell", "/api/cell", {}),
        ("get", "/api/cell/reachability/{at_id}", f"/api/cell/reachability/{at['id']}", {}),
        ("get", "/api/demos", "/api/demos", {}),
        ("get", "/api/health", "/api/health", {}),
        ("delete", "/api/lock", "/api/lock", {"headers": holder}),
        ("delete", "/api/control", "/api/control", {"headers": holder}),
    ]  # fmt: skip
    for method, route, url, kwargs in calls:
        answer = _call(client, method, url, **kwargs)
        _validate(spec, method, route, answer.status_code, answer.json())


def test_answers_keep_every_key_the_services_give(app: RunningApp) -> None:
    """The models pass the services' data through: same keys, same values."""
    client, console = app.client, app.console
    assert client.get("/api/control/latch").json() == console.latch.as_dict()
    assert client.get("/api/calibration/fingers").json() == console.finger_calibration.status()
    assert client.get("/api/cell").json() == json.loads(json.dumps(console.cell_json()))
    teleop = client.get("/api/teleop").json()
    assert set(teleop) == set(console.teleop.status())


def test_a_key_the_model_does_not_declare_fails_the_route(
    app: RunningApp, monkeypatch: pytest.MonkeyPatch
) -> None:
    latch = app.console.latch
    original = latch.as_dict
    monkeypatch.setattr(latch, "as_dict", lambda: {**original(), "undeclared": 1})
    client = TestClient(app.client.app, raise_server_exceptions=False, base_url=app.client.base_url)
    answer = client.get("/api/control/latch")
    assert answer.status_code == 500


def _calls(dependant: Dependant) -> Iterator[object]:
    for sub in dependant.dependencies:
        yield sub.call
        yield from _calls(sub)


def test_route_dependencies_never_wait_for_the_thread_pool() -> None:
    """Every server.web.deps getter a route resolves is async (a sync one would run in the pool
    the e-stop must not wait for, server/web/safety_path.py)."""
    modules = ROUTE_MODULES
    used = {
        call
        for module in modules
        for route in module.router.routes
        if isinstance(route, APIRoute)
        for call in _calls(route.dependant)
        if getattr(call, "__module__", None) == deps.__name__
    }
    assert deps.get_teleop in used and deps.get_store in used
    assert all(inspect.iscoroutinefunction(call) for call in used), used
