"""Cell state in the database: migration 3, registrations, per-AT reachability by cell."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from sqlalchemy import inspect, text

from mapping.reachability import Reachability
from server.core.settings import Settings
from server.storage import MIGRATIONS, StorageError, Store, migrate
from server.storage.cell_store import CellStore
from sim.transforms import se3
from tests.support.store_samples import MICROWAVE, component_id, sample_at_set


def test_migration_3_adds_the_cell_state_to_a_version_2_database(tmp_path: Path) -> None:
    s = Store.from_settings(Settings(data_dir=tmp_path))
    s.add_appliance_from_file(MICROWAVE)
    record = s.save_at_set(component_id(s, "C"), None, sample_at_set())
    with s.engine.begin() as c:  # make it look like a version 2 database
        c.execute(text("DROP TABLE episodes"))  # migration 4's
        c.execute(text("DROP TABLE cell_registrations"))
        c.execute(text("ALTER TABLE ats DROP COLUMN reachability"))
        c.execute(text("DELETE FROM schema_version WHERE version > 2"))
    assert migrate(s.engine, MIGRATIONS) == len(MIGRATIONS)
    assert "cell_registrations" in inspect(s.engine).get_table_names()
    assert "reachability" in {c["name"] for c in inspect(s.engine).get_columns("ats")}
    assert s.get_at(record.at_ids[0]).template.id == record.at_set.templates[0].id  # kept
    s.close()


@pytest.fixture
def cells(tmp_path: Path) -> CellStore:
    store = Store.from_settings(Settings(data_dir=tmp_path))
    yield CellStore(store)
    store.close()


def test_registrations_round_trip_and_the_newest_wins(cells: CellStore) -> None:
    assert cells.latest_registration("default") is None
    points = np.arange(9.0).reshape(3, 3) / 10
    first = cells.save_registration(
        "default", se3(translation=[0.5, 0, 0.6]), points, points, [0.001] * 3
    )
    second = cells.save_registration(
        "default", se3(translation=[0.51, 0, 0.6]), points, points, [0.002] * 3, note="again"
    )
    cells.save_registration("other", np.eye(4), points, points, [0.0] * 3)
    latest = cells.latest_registration("default")
    assert latest is not None and latest.id == second.id != first.id
    np.testing.assert_allclose(latest.world_T_appliance[:3, 3], [0.51, 0, 0.6])
    np.testing.assert_allclose(latest.residuals, [0.002] * 3)
    assert latest.appliance_points.shape == (3, 3) and latest.note == "again"


@pytest.mark.parametrize(
    ("pose", "residuals", "match"),
    [
        (np.full((4, 4), np.nan), [0.0] * 3, "rigid"),
        (np.diag([2.0, 1.0, 1.0, 1.0]), [0.0] * 3, "rigid"),
        (np.eye(4), [0.0] * 2, "appliance_points"),
    ],
)
def test_bad_registrations_are_refused(cells: CellStore, pose, residuals, match) -> None:
    points = np.arange(9.0).reshape(3, 3)
    with pytest.raises(StorageError, match=match):
        cells.save_registration("default", pose, points, points, residuals)
    assert cells.latest_registration("default") is None


def test_reachability_is_kept_per_cell(tmp_path: Path) -> None:
    store: Store = Store.from_settings(Settings(data_dir=tmp_path))
    store.add_appliance_from_file(MICROWAVE)
    record = store.save_at_set(component_id(store, "C"), None, sample_at_set())
    cells = CellStore(store)
    ids = list(record.at_ids)
    assert cells.reachability(ids, "cell-a") == {}
    reached = Reachability(
        True, "", tuple(0.1 * i for i in range(7)), se3(translation=[0.3, 0, 0.2])
    )
    cells.set_reachability(ids[0], "cell-a", reached)
    cells.set_reachability(ids[1], "cell-a", Reachability(False, "out of reach"))
    cells.set_reachability(ids[2], "cell-b", reached)
    found = cells.reachability(ids, "cell-a")
    assert set(found) == {ids[0], ids[1]}
    assert found[0 + ids[0]].arm_q == reached.arm_q and found[ids[1]].reason == "out of reach"
    np.testing.assert_allclose(found[ids[0]].torso_T_tool0, reached.torso_T_tool0)
    assert set(cells.reachability(ids, "cell-b")) == {ids[2]}
    store.close()
