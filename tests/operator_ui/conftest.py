"""A console scene on a real viser server with one connected console (no browser)."""

from __future__ import annotations

from collections.abc import Iterator
from types import SimpleNamespace

import pytest
import viser

from operator_ui import cell as cell_module
from operator_ui.component_panel import ComponentPanel
from operator_ui.scene import ConsoleScene
from sim import appliance as appliance_module
from sim.appliance import Appliance
from tests.viewer_client import Viewer, wait_for


@pytest.fixture(scope="module")
def cell() -> cell_module.CellLayout:
    return cell_module.load(cell_module.default_cell_path())


@pytest.fixture(scope="module")
def appliance(cell: cell_module.CellLayout) -> Appliance:
    return appliance_module.load(cell.appliance_path)


@pytest.fixture(scope="module")
def console(cell: cell_module.CellLayout, appliance: Appliance) -> Iterator[SimpleNamespace]:
    """A scene with one connected console (a viewer without a browser) and its panel."""
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    clicks: list[str] = []
    selected: list[str] = []
    opened: list[ComponentPanel] = []
    scene = ConsoleScene(
        server, appliance, cell,
        on_ghost_click=lambda panel, key: clicks.append(key),
        on_component_select=lambda panel, name: selected.append(name),
        on_console_open=opened.append,
    )  # fmt: skip
    viewer = Viewer(server)
    wait_for(lambda: scene.panel(viewer.client_id) is not None, what="the console's panel")
    panel = scene.panel(viewer.client_id)
    assert opened == [panel]
    yield SimpleNamespace(
        server=server, scene=scene, clicks=clicks, selected=selected, panel=panel, viewer=viewer
    )
    viewer.close()
    server.stop()
