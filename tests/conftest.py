"""Fixtures every test package may use: the database back ends (tests/support/database.py)."""

from __future__ import annotations

import pytest

from tests.support.database import (  # noqa: F401 (fixtures)
    backend,
    database_url,
    databases,
    module_databases,
    parametrize_backends,
    postgres_server,
)


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    parametrize_backends(metafunc)
