"""One exception root per package (STYLE 8): every public exception a package defines derives
from its root in its errors.py and is named ...Error; a configuration or file error is not a
ConnectionError."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import pytest

ROOTS = {
    "sim": "sim.errors.SimError",
    "drivers": "drivers.errors.DriverError",
    "mapping": "mapping.errors.MappingError",
    "operator_ui": "operator_ui.errors.OperatorUiError",
    "server": "server.errors.ServerError",
}


def _resolve(dotted: str) -> type[BaseException]:
    module, name = dotted.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)


def _public_exceptions(package: str) -> list[type[BaseException]]:
    found = []
    root_module = importlib.import_module(package)
    for info in pkgutil.walk_packages(root_module.__path__, f"{package}."):
        module = importlib.import_module(info.name)
        for name, value in vars(module).items():
            if (
                inspect.isclass(value)
                and issubclass(value, BaseException)
                and value.__module__ == module.__name__
                and not name.startswith("_")
            ):
                found.append(value)
    return found


@pytest.mark.parametrize("package", sorted(ROOTS))
def test_every_public_exception_derives_from_the_package_root(package: str) -> None:
    root = _resolve(ROOTS[package])
    exceptions = _public_exceptions(package)
    assert root in exceptions
    strays = [e.__qualname__ for e in exceptions if not issubclass(e, root)]
    badly_named = [e.__qualname__ for e in exceptions if not e.__name__.endswith("Error")]
    assert not strays, f"{package}: not under {root.__name__}: {strays}"
    assert not badly_named, f"{package}: names not ending in Error: {badly_named}"


def test_one_calibration_error_name_per_meaning() -> None:
    names = [e.__name__ for package in ROOTS for e in _public_exceptions(package)]
    assert len(names) == len(set(names)), sorted(n for n in names if names.count(n) > 1)


def test_config_and_file_errors_are_not_connection_errors() -> None:
    from drivers.errors import DriverConfigError, DriverConnectionError, DriverError
    from drivers.glove.bvh_file import BvhFileError
    from drivers.hand.register_map import RegisterMapError

    for error in (DriverError, DriverConfigError, RegisterMapError, BvhFileError):
        assert not issubclass(error, ConnectionError), error
    assert issubclass(DriverConnectionError, ConnectionError)
