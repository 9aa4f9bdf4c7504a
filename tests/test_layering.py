"""The packages import each other in one direction only: the top-level packages (assets <- sim
<- drivers <- mapping <- operator_ui <- server), and inside server/ its rooms in the order
docs/conventions.md writes down. Imports inside functions count too, so a cycle cannot hide
behind a lazy import."""

from __future__ import annotations

import ast
from collections.abc import Callable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORDER = ("assets", "sim", "drivers", "mapping", "operator_ui", "server")
# server/'s rooms, lowest first: a room may import only the rooms before it.
SERVER_ORDER = (
    "errors",
    "core",
    "storage",
    "safety",
    "teleop",
    "calibration",
    "demos",
    "jobs",
    "console",
    "uploads",
    "web",
    "cli",
)
# What may sit at server/'s top level besides its rooms.
SERVER_TOP_LEVEL = {"__init__.py", "errors.py"}


def _imported_modules(path: Path) -> list[str]:
    """Every absolute module name `path` imports (`from a import b` counts `a` and `a.b`)."""
    modules: list[str] = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            modules.append(node.module)
            modules.extend(f"{node.module}.{alias.name}" for alias in node.names)
        elif isinstance(node, ast.Import):
            modules.extend(alias.name for alias in node.names)
    return modules


def _upward_imports(
    order: tuple[str, ...],
    unit_of_path: dict[Path, str],
    unit_of_module: Callable[[str], str | None],
) -> list[str]:
    """'a imports b (module) in file' for each import of a unit later in `order`."""
    upward = set()
    for path, unit in unit_of_path.items():
        for module in _imported_modules(path):
            imported = unit_of_module(module)
            if imported is not None and order.index(imported) > order.index(unit):
                upward.add(f"{unit} imports {imported} ({module}) in {path}")
    return sorted(upward)


def _package_of_module(module: str) -> str | None:
    top = module.split(".")[0]
    return top if top in ORDER else None


def _room_of_module(module: str) -> str | None:
    parts = module.split(".")
    if parts[0] != "server" or len(parts) < 2:
        return None
    return parts[1] if parts[1] in SERVER_ORDER else None


def _room_of_path(path: Path) -> str:
    parts = path.relative_to(ROOT / "server").parts
    return parts[0] if len(parts) > 1 else Path(parts[0]).stem


def test_packages_import_only_the_layers_below_them() -> None:
    files = {path: package for package in ORDER for path in (ROOT / package).rglob("*.py")}
    assert not _upward_imports(ORDER, files, _package_of_module)


def test_server_rooms_import_only_the_rooms_below_them() -> None:
    files = {
        path: _room_of_path(path)
        for path in (ROOT / "server").rglob("*.py")
        if path.name != "__init__.py" or path.parent != ROOT / "server"
    }
    assert set(files.values()) <= set(SERVER_ORDER), set(files.values()) - set(SERVER_ORDER)
    assert not _upward_imports(SERVER_ORDER, files, _room_of_module)


def test_server_top_level_holds_only_its_rooms() -> None:
    loose = {p.name for p in (ROOT / "server").glob("*.py")} - SERVER_TOP_LEVEL
    assert not loose, f"modules at server/'s top level, not in a room: {sorted(loose)}"
    rooms = {p.name for p in (ROOT / "server").iterdir() if (p / "__init__.py").is_file()}
    assert rooms == set(SERVER_ORDER) - {"errors"}, rooms ^ (set(SERVER_ORDER) - {"errors"})


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    """The rule can fail: a lazy import of a higher room inside a function is reported."""
    probe = tmp_path / "probe.py"
    probe.write_text("def f():\n    from server.web.app import build_app\n", encoding="utf-8")
    found = _upward_imports(SERVER_ORDER, {probe: "core"}, _room_of_module)
    assert found == [
        f"core imports web (server.web.app) in {probe}",
        f"core imports web (server.web.app.build_app) in {probe}",
    ]
