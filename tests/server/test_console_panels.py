"""Every console (viser client) has its own component choice, opened on connect and freed on
disconnect; the lock is one for all of them."""

from __future__ import annotations

import gc
import time
import weakref
from collections.abc import Iterator

import pytest

from server.console.runtime import ConsoleRuntime
from tests.server.conftest import RunningApp, app_with_sample_sets
from tests.viewer_client import Viewer, wait_for


@pytest.fixture(scope="module")
def running_app(tmp_path_factory: pytest.TempPathFactory) -> Iterator[RunningApp]:
    """A console on a data dir that already holds AT sets for the shipped parts (no jobs)."""
    yield from app_with_sample_sets(tmp_path_factory, "panels-data")


def two_ats_of_different_components(client) -> tuple[dict, dict, dict, dict]:
    """(c1, its best AT, c2, its best AT): two components with ATs."""
    found = []
    for component in client.get("/api/components").json():
        ats = client.get(f"/api/components/{component['id']}/ats").json()
        if ats:
            found.append((component, ats[0]))
    (c1, at1), (c2, at2) = found[:2]
    return c1, at1, c2, at2


def _viewer(console: ConsoleRuntime) -> Viewer:
    """A viewer on the console's viser port, with the secret the relay presents."""
    return Viewer(console.viser, console.viewer_gate.headers())


def _panel(console: ConsoleRuntime, viewer: Viewer):
    wait_for(lambda: console.scene.panel(viewer.client_id) is not None, what="its panel")
    panel = console.scene.panel(viewer.client_id)
    assert panel.drawn.wait(20.0), "its component was not drawn"
    return panel


def test_a_console_gets_its_own_state_on_connect_freed_on_disconnect(
    running_app: RunningApp,
) -> None:
    console, client = running_app.console, running_app.client
    client.delete("/api/lock")
    c1, _, _, _ = two_ats_of_different_components(client)
    console.targets.select_component(c1["name"])
    assert console.scene.panels() == []  # no browser yet: no per-console state
    freed = []
    for _ in range(3):
        with _viewer(console) as viewer:
            panel = _panel(console, viewer)
            assert console.scene.panels() == [panel] and panel.client_id == viewer.client_id
            assert panel.component == c1["name"]  # the default, with its set
            assert panel.at_set == console.targets.shown(c1["name"]).at_set
            assert len(panel.ghosts.shown_ids) >= 1
            freed.append(weakref.ref(panel))
            del panel
        wait_for(lambda: console.scene.panel(viewer.client_id) is None, what="freed")
        assert console.scene.panels() == []
    # Nothing keeps a closed panel: a callback still running as its browser left (a camera
    # update's label layout, the strip's refresh) lets go of it when it returns, within 5 s.
    deadline = time.monotonic() + 5.0
    while True:
        gc.collect()
        alive = [ref() is not None for ref in freed]
        if not any(alive) or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    assert alive == [False, False, False]


def test_component_choice_is_per_console_and_the_lock_shared(running_app: RunningApp) -> None:
    console, client = running_app.console, running_app.client
    c1, at1, c2, _ = two_ats_of_different_components(client)
    client.delete("/api/lock")
    console.targets.select_component(c1["name"])
    with _viewer(console) as first, _viewer(console) as second:
        one, two = _panel(console, first), _panel(console, second)
        assert one.component == two.component == c1["name"]
        two.component_dropdown.value = c2["name"]  # the second operator's choice
        wait_for(lambda: two.component == c2["name"], what="the second console to show c2")
        assert one.component == c1["name"] and one.component_dropdown.value == c1["name"]
        assert client.get("/api/health").json()["selected"] == c1["name"]  # the default stays
        one.component_dropdown.value = c2["name"]  # and the other way round
        two.component_dropdown.value = c1["name"]
        wait_for(lambda: (one.component, two.component) == (c2["name"], c1["name"]))
        # The second console locks one of its ghosts: the lock is every console's.
        two.ghosts.on_click(at1["key"])
        if client.get("/api/lock").json()["at_key"] != at1["key"]:  # out of the arm's reach
            assert "not reachable" in console.scene.details_markdown.content
            two.ghosts.on_click(at1["key"])  # the confirming second click
        assert client.get("/api/lock").json()["at_key"] == at1["key"]
        assert console.scene.locked == at1["key"] and console.targets.locked.at_id == at1["id"]
        assert two.ghosts.locked == at1["key"]
        assert one.ghosts.locked is None and one.component == c2["name"]  # its choice kept
        assert "Locked target" in console.scene.details_markdown.content  # shared panel
        one.component_dropdown.value = c1["name"]  # on the locked part: drawn locked there too
        wait_for(lambda: one.ghosts.locked == at1["key"], what="the lock in the first console")
        # A console connecting while a lock is drawn opens on the locked component ...
        console.targets.select_component(c2["name"])
        with _viewer(console) as third:
            assert _panel(console, third).component == c1["name"]
        # ... else on the default; an API choice moves every console.
        client.delete("/api/lock")
        assert one.ghosts.locked is None and two.ghosts.locked is None
        assert one.component == two.component == c2["name"]
        with _viewer(console) as fourth:
            assert _panel(console, fourth).component == c2["name"]
    wait_for(lambda: console.scene.panels() == [], what="every panel freed")


def test_the_ghosts_panel_counts_the_reachable_ats(running_app: RunningApp) -> None:
    """Each console's Ghosts panel says how many of its part's ATs the arm reaches (the
    others drawn dark grey), again when the reachability of that part arrives."""
    console, client = running_app.console, running_app.client
    client.delete("/api/lock")
    c1, _, c2, _ = two_ats_of_different_components(client)
    console.targets.select_component(c1["name"])
    with _viewer(console) as viewer:
        panel = _panel(console, viewer)
        for name in (c1["name"], c2["name"]):
            panel.component_dropdown.value = name
            wait_for(lambda name=name: panel.component == name, what=f"{name} shown")
            shown = console.targets.shown(name)
            total = len(shown.at_set.templates)
            reachable = total - len(shown.unreachable)
            line = f"**Reachable:** {reachable} of {total} ATs"
            assert panel.controls.reach_markdown.content.startswith(line)
            assert ("dark grey" in panel.controls.reach_markdown.content) == (reachable < total)
            assert panel.ghosts.unreachable == frozenset(shown.unreachable)
        panel.controls.reach_markdown.content = ""
        console.targets.on_reachability_done(c2["name"], reachable, total)
        assert panel.controls.reach_markdown.content.startswith(line)


def test_shared_panels_act_as_the_console_that_clicked(running_app: RunningApp) -> None:
    """The finger-calibration and cell panels every console shares: a click runs as the
    browser that clicked, so the holder's click acts and a bystander's is refused, whoever
    else (an API script) holds or does not hold control."""
    console = running_app.console
    calibration = console.calibration_panel.buttons
    cell = console.cell_view.panel
    console.cell_view.pointer.clear()
    with _viewer(console) as holder, _viewer(console) as bystander:
        wait_for(lambda: holder.client_id in console.consoles.panels, what="the holder's panel")
        wait_for(lambda: bystander.client_id in console.consoles.panels, what="the other panel")
        holder.click(console.consoles.panels[holder.client_id].take_button)
        wait_for(lambda: console.control.holder() is not None, what="control taken")
        assert console.control.holder().name == f"console-{holder.client_id}"
        try:
            bystander.click(calibration["Start calibration"])  # refused, told in the panel
            bystander.click(cell.record_button)
            # The holder's later click is handled after them (one executor, first in first
            # out): it records a point; the final count shows the bystander's recorded none.
            holder.click(cell.record_button)
            wait_for(lambda: len(console.cell_view.pointer.appliance_points) == 1, 20, "a point")
            assert console.finger_calibration.session is None  # the bystander's did not start
            holder.click(calibration["Start calibration"])
            wait_for(lambda: console.finger_calibration.session is not None, 20, "calibration")
            bystander.click(calibration["Cancel calibration"])  # anyone may cancel
            wait_for(lambda: console.finger_calibration.session is None, 20, "cancelled")
            assert len(console.cell_view.pointer.appliance_points) == 1  # only the holder's
        finally:
            console.finger_calibration.cancel()
            console.cell_view.pointer.clear()
    wait_for(lambda: console.control.holder() is None, what="control freed on disconnect")
