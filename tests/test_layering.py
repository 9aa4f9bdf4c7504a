"""The top-level packages import each other in one direction only (assets <- sim <- drivers <-
mapping <- operator_ui <- server): no import cycle between packages."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ORDER = ("assets", "sim", "drivers", "mapping", "operator_ui", "server")


def _imported_packages(package: str) -> dict[str, set[str]]:
    """{imported top-level package: files of `package` importing it} (absolute imports)."""
    found: dict[str, set[str]] = {}
    for path in (ROOT / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                modules = [node.module]
            elif isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            else:
                continue
            for module in modules:
                top = module.split(".")[0]
                if top in ORDER and top != package:
                    found.setdefault(top, set()).add(str(path.relative_to(ROOT)))
    return found


def test_packages_import_only_the_layers_below_them() -> None:
    upward = []
    for rank, package in enumerate(ORDER):
        for imported, files in _imported_packages(package).items():
            if ORDER.index(imported) > rank:
                upward.append(f"{package} imports {imported} in {sorted(files)}")
    assert not upward, upward
