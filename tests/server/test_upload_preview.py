"""The upload preview's placement check against the shipped microwave's housing and parts."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from assets import asset_path
from server.uploads.preview import check_placement
from sim import appliance as appliance_data
from sim.component_mesh import load_component_mesh
from sim.physics_scene import MeshBody
from sim.transforms import se3


@pytest.fixture(scope="module")
def microwave():
    return appliance_data.load(asset_path("appliances", "microwave", "microwave.yaml"))


def _box(size, position) -> MeshBody:
    mesh = trimesh.creation.box(size)
    return MeshBody(np.asarray(mesh.vertices), np.asarray(mesh.faces), se3(None, position))


def _parts(microwave):
    return [(c.name, MeshBody(*_mesh(c), c.appliance_T_object)) for c in microwave.components]


def _mesh(component):
    mesh = load_component_mesh(component.mesh_path)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def test_a_part_through_the_front_wall_overlaps_it(microwave) -> None:
    check = check_placement(
        _box((0.04, 0.04, 0.04), (0.14, -0.19, 0.2)), microwave.panels, _parts(microwave)
    )
    assert not check.fits and "panel casing_front" in check.overlaps
    assert check.message().startswith("overlaps ") and "casing_front" in check.message()


def test_a_part_on_another_part_overlaps_it(microwave) -> None:
    c = next(x for x in microwave.components if x.name == "C")
    check = check_placement(
        _box((0.03, 0.03, 0.03), c.appliance_T_object[:3, 3]), microwave.panels, _parts(microwave)
    )
    assert "part C" in check.overlaps


def test_a_part_in_the_open_bay_fits_and_says_how_close(microwave) -> None:
    check = check_placement(
        _box((0.03, 0.03, 0.03), (0.17, -0.05, 0.24)), microwave.panels, _parts(microwave)
    )
    assert check.fits and check.nearest is not None and check.gap_m > 0.005
    assert check.message() == f"fits: {1000 * check.gap_m:.0f} mm from {check.nearest}"
    assert check_placement(_box((0.03,) * 3, (0, 0, 0)), [], []).message().startswith("stands")
