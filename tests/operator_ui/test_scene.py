"""The console scene on a real viser server with a generated AT set (no browser)."""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import viser

from operator_ui import cell as cell_module
from operator_ui.appliance_view import (
    COMPONENT_RGB,
    OUTLINE_PANEL_AREA_M2,
    SELECTED_COMPONENT_RGB,
    part_label,
)
from operator_ui.component_panel import ComponentPanel
from operator_ui.errors import CellLayoutError, OperatorUiError
from operator_ui.ghost_controls import DEFAULT_TOP_N
from operator_ui.ghost_style import DIM_GREY_MIX, GHOST_OPACITY, ghost_label
from operator_ui.ghosts import LOCKED_GHOST_OPACITY
from operator_ui.guidance import pregrasp_pose
from sim import at_file
from sim.at_selection import d_h_color
from sim.hand_spec import ALL_LINK_NAMES
from sim.transforms import invert, wxyz_position_from_se3
from tests.support.store_samples import DEFAULT_CELL_ATS
from tests.viewer_client import Viewer, wait_for


@pytest.fixture(scope="module")
def at_set(appliance):
    # B's set of the default cell as stored (full-size run, 3 ATs): the scene's business is to
    # show a set, whatever the validation that made it (generation is tested in tests/sim).
    (b_set,) = [s for s in at_file.load(DEFAULT_CELL_ATS) if s.component == "B"]
    assert len(b_set.templates) >= 2
    return b_set


def _rank_rgb(index: int, count: int) -> np.ndarray:
    """The default (rank) colour of the set's #index+1 of `count`, 0-255, unrounded."""
    return np.array(d_h_color(index / (count - 1))) * 255


def _nodes(host: viser.ViserServer | viser.ClientHandle) -> dict:
    return host.scene._handle_from_node_name


def _show(console, name: str, at_set) -> None:
    console.panel.show_ats(name, console.scene.vis_T_object(name), at_set)


def _instances(panel: ComponentPanel) -> int:
    counts = {h.batched_positions.shape[0] for h in panel.ghosts.handles.values()}
    assert len(counts) <= 1
    return counts.pop() if counts else 0


def _click(handle: viser.BatchedMeshHandle, index: int) -> None:
    event = SimpleNamespace(instance_index=index, target=handle, client=None)
    for entry in handle._impl.click_cb:
        entry.callback(event)


def test_cell_layout_and_t_map(cell) -> None:
    # The torso link stands on the robot base at the torso joint's published offset.
    base_T_torso = np.linalg.inv(cell.world_T_robot_base) @ cell.vis_T_base
    np.testing.assert_allclose(base_T_torso[:3, 3], [0.045, 0.0, 0.7296], atol=1e-12)
    np.testing.assert_allclose(cell.t_map @ cell.sim_T_base, cell.vis_T_base, atol=1e-12)
    np.testing.assert_allclose(cell.t_map, cell.world_T_appliance, atol=1e-12)
    bay_centre = cell.t_map @ np.array([0.14, 0.0, 0.15, 1.0])
    # In front of the robot, on the right arm's side (-y), on the table.
    assert bay_centre[:3] == pytest.approx([0.45, -0.34, 0.65], abs=1e-9)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda t: t.replace("atconsole.cell", "other"), "not a cell file"),
        (lambda t: t.replace("version: 2", "version: 9"), "unsupported version"),
        (lambda t: t.replace("version: 2", "version: 1"), "world_T_robot_base"),
        (lambda t: t.replace("torso_angle: 0.0", "torso_angle: 4.0"), "torso_angle"),
        (lambda t: t.replace("torso_angle: 0.0", "torso_angle: .nan"), "torso_angle"),
        (lambda t: t.replace("world_T_appliance:", "world_T_other:"), "world_T_appliance"),
        (lambda t: t.replace("[0.86602540378443865,", "[1.86602540378443865,"), "unit norm"),
        (lambda t: t.replace("../arm/sda5f.urdf", "../arm/none.urdf"), "does not exist"),
        (lambda t: t.replace("[-0.361, 1.295", "[9.9, 1.295"), "joint limits"),
        (
            lambda t: t + "tool0_T_palm: {position: [0, 0, 0.1], wxyz: [0, 0, 0]}\n",
            "tool0_T_palm",
        ),
    ],
)
def test_bad_cell_files_are_rejected(tmp_path: Path, edit, message: str) -> None:
    source = cell_module.default_cell_path()
    folder = tmp_path / "cell"
    folder.mkdir()
    for name in ("appliances", "arm", "hand"):
        (tmp_path / name).symlink_to(source.parent.parent / name)
    path = folder / "cell.yaml"
    path.write_text(edit(source.read_text()))
    with pytest.raises(CellLayoutError, match=message):
        cell_module.load(path)


def test_housing_and_components_are_in_the_scene(console, appliance) -> None:
    nodes = _nodes(console.server)
    outlined = 0
    open_side = console.scene.appliance_view.open_panels
    # The cut-away: the outer casing panels facing the operator's camera, never the inner
    # cavity wall or the far side.
    assert {"casing_front", "casing_right"} <= open_side
    assert not open_side & {"cavity_wall", "casing_back", "casing_left", "casing_bottom"}
    for panel in appliance.panels:
        if np.prod(sorted(panel.size)[1:]) > OUTLINE_PANEL_AREA_M2:
            outlined += 1  # a large sheet-metal panel: its edges are drawn
        drawn = f"/appliance/housing/{panel.name}" in nodes
        assert drawn == (panel.name not in open_side)  # solid unless cut away
    assert outlined >= 6  # casing panels, cover, cavity wall
    outline = nodes["/appliance/housing/outline"]
    assert len(outline.points) == 12 * outlined  # 12 edges per large panel, cut away or not
    for component in appliance.components:
        node = nodes[f"/appliance/components/{component.name}"]
        wxyz, position = wxyz_position_from_se3(console.scene.vis_T_object(component.name))
        np.testing.assert_allclose(node.position, position, atol=1e-6)
        label = nodes[f"/appliance/labels/{component.name}"]
        assert label.text == part_label(component.name, component.description)
        assert label.text.startswith(f"{component.name} · ") and len(label.text) <= 30
    assert any(name.startswith("/robot/arm/") for name in nodes)
    assert f"/robot/hand/{ALL_LINK_NAMES[-1]}" in nodes


def test_ghosts_are_batched_with_poses_and_colours(console, at_set) -> None:
    scene = console.panel
    _show(console, "B", at_set)
    n = len(at_set.templates)
    assert set(scene.ghosts.handles) == set(ALL_LINK_NAMES)
    assert _instances(scene) == min(DEFAULT_TOP_N, n)  # the best few by default
    scene.controls.top_n_slider.value = n  # the rest on demand
    assert _instances(scene) == n
    ids = scene.ghosts.shown_ids
    by_id = {t.id: t for t in at_set.templates}
    palm = scene.ghosts.handles["palm"]
    assert palm.name == "/ats/B/palm"
    for i, at_id in enumerate(ids):
        expected = console.scene.t_map @ at_set_pose(console, at_id) @ by_id[at_id].object_T_palm
        np.testing.assert_allclose(palm.batched_positions[i], expected[:3, 3], atol=1e-6)
        np.testing.assert_array_equal(palm.batched_colors[i], np.rint(_rank_rgb(i, n)))
    assert palm.opacity == GHOST_OPACITY and palm.batched_opacities is None  # solid, no rebuild
    assert list(ids) == [t.id for t in at_set.templates]  # the set's rank order: holders first
    assert scene.ghosts.labels == []  # no lock: no ghost labels (ranks are in the panel)


def test_colour_by_robustness(console, at_set) -> None:
    scene = console.panel
    _show(console, "B", at_set)
    scene.controls.top_n_slider.value = len(at_set.templates)
    scene.controls.color_mode_dropdown.value = "robustness (simulated)"
    palm = scene.ghosts.handles["palm"]
    by_id = {t.id: t for t in at_set.templates}
    for i, at_id in enumerate(scene.ghosts.shown_ids):
        expected = np.rint(np.array(d_h_color(1.0 - by_id[at_id].robustness)) * 255)
        np.testing.assert_array_equal(palm.batched_colors[i], expected)
    scene.controls.color_mode_dropdown.value = "rank in the set"
    assert "Validation:" in scene.controls.validation_markdown.content
    assert at_set.stats.validation.verdict in scene.controls.validation_markdown.content


def at_set_pose(console, at_id: str) -> np.ndarray:
    return invert(console.scene.t_map) @ console.scene.vis_T_object("B")


def test_filters_change_the_instance_count(console, at_set) -> None:
    scene = console.panel
    _show(console, "B", at_set)
    n = len(at_set.templates)
    scene.controls.top_n_slider.value = n
    low = sum(t.quality == "Low" for t in at_set.templates)
    scene.controls.quality_checkboxes["Low"].value = False
    assert _instances(scene) == n - low
    scene.controls.quality_checkboxes["Low"].value = True
    scene.controls.top_n_slider.value = 2
    assert _instances(scene) == 2 and scene.controls.top_n_slider.max == n
    scene.controls.show_ghosts_checkbox.value = False
    assert scene.ghosts.handles == {} and "/ats/B/palm" not in _nodes(console.viewer.client)
    scene.controls.show_ghosts_checkbox.value = True
    scene.controls.top_n_slider.value = n
    assert _instances(scene) == n


def test_lock_draws_only_the_target_with_its_approach(console, at_set) -> None:
    scene = console.panel
    _show(console, "B", at_set)
    scene.controls.top_n_slider.value = len(at_set.templates)
    ids = scene.ghosts.shown_ids
    console.clicks.clear()
    _click(scene.ghosts.handles["index_distal"], 1)
    _click(scene.ghosts.handles["palm"], 99)  # out of range: ignored
    assert console.clicks == [ids[1]]
    target = console.scene.vis_T_object("B") @ scene.ghosts.template(ids[1]).object_T_palm
    standoff = scene.ghosts.template(ids[1]).approach.standoff_m
    drawn = dict(scene.ghosts.handles)
    assert scene.ghosts.labels == []
    scene.set_locked(ids[1])  # the console's locked ghost
    console.scene.set_locked(ids[1], target, standoff)  # the approach, drawn for every console
    assert console.scene.locked == ids[1]
    # The same batches with new instances (no geometry sent again), the target labelled alone.
    assert all(scene.ghosts.handles[link] is handle for link, handle in drawn.items())
    # Translucent once locked, so the live hand shows through it (its material only).
    assert all(h.opacity == LOCKED_GHOST_OPACITY for h in scene.ghosts.handles.values())
    # Only the locked ghost is drawn, in its own (rank) colour, with its approach.
    assert scene.ghosts.shown_ids == (ids[1],) and _instances(scene) == 1
    label = f"{scene.ghosts.component} · {ghost_label(2, scene.ghosts.template(ids[1]))}"
    assert [h.text for h in scene.ghosts.labels] == [label]
    locked_colour = np.rint(_rank_rgb(1, len(ids)))
    np.testing.assert_array_equal(scene.ghosts.handles["palm"].batched_colors[0], locked_colour)
    np.testing.assert_allclose(
        scene.ghosts.handles["palm"].batched_positions[0], target[:3, 3], atol=1e-6
    )
    nodes = _nodes(console.server)
    assert "/target/approach/path" not in _nodes(console.viewer.client)  # shared, not its own
    pregrasp = pregrasp_pose(target, standoff)
    np.testing.assert_allclose(nodes["/target/approach/pregrasp"].position, pregrasp[:3, 3])
    np.testing.assert_allclose(
        nodes["/target/approach/path"].points[0], [pregrasp[:3, 3], target[:3, 3]], atol=1e-6
    )
    assert np.linalg.norm(pregrasp[:3, 3] - target[:3, 3]) == pytest.approx(standoff)
    # The others on demand: greyed, the target in its colour; only colours change.
    scene.controls.others_checkbox.value = True
    assert scene.ghosts.shown_ids == ids
    handle = scene.ghosts.handles["middle_proximal"]
    # One material for the batch: the greyed others are as translucent as the target.
    assert handle.opacity == LOCKED_GHOST_OPACITY and handle.batched_opacities is None
    np.testing.assert_array_equal(handle.batched_colors[1], locked_colour)
    for i in range(len(ids)):
        if i != 1:  # every other ghost is greyed
            own = _rank_rgb(i, len(ids))
            greyed = np.rint((1 - DIM_GREY_MIX) * own + DIM_GREY_MIX * 128)
            np.testing.assert_array_equal(handle.batched_colors[i], greyed)
    scene.controls.top_n_slider.value = 1  # the locked AT stays drawn when filtered out
    assert scene.ghosts.shown_ids == (ids[0], ids[1])
    scene.controls.others_checkbox.value = False
    scene.set_locked(None)  # unlocked: the filtered ghosts again, no approach
    console.scene.set_locked(None)
    assert console.scene.locked is None
    assert scene.ghosts.shown_ids == (ids[0],)
    assert "/target/approach/path" not in _nodes(console.server)
    scene.controls.top_n_slider.value = len(ids)
    own = np.rint([_rank_rgb(i, len(ids)) for i in range(len(ids))])
    np.testing.assert_array_equal(scene.ghosts.handles["palm"].batched_colors, own)
    assert scene.ghosts.handles["palm"].opacity == GHOST_OPACITY  # solid again
    scene.set_locked("no-such-at")  # not among its ghosts (e.g. of another set): none drawn
    assert scene.ghosts.locked is None


def test_next_and_previous_step_in_rank_order(console, at_set) -> None:
    scene = console.panel
    _show(console, "B", at_set)
    ranked = [t.id for t in at_set.templates]
    console.clicks.clear()
    scene._step(+1)  # nothing locked: the best
    scene.set_locked(console.clicks[-1])
    scene._step(+1)
    scene.set_locked(console.clicks[-1])
    scene._step(-1)
    scene._step(-1)  # a step is a click: the lock stays the second until the server sets it
    assert console.clicks == [ranked[0], ranked[1], ranked[0], ranked[0]]
    scene.set_locked(ranked[0])
    scene._step(-1)  # wraps to the last
    assert console.clicks[-1] == ranked[-1]
    scene.controls.quality_checkboxes["High"].value = False  # steps skip the hidden levels
    assert all(t.quality != "High" for t in at_set.templates if t.id in scene.ghosts.ranked_ids())
    scene.controls.quality_checkboxes["High"].value = True
    scene.set_locked(None)


def test_selected_component_is_highlighted_in_its_console_and_described(console, appliance) -> None:
    scene = console.panel
    shared, own = _nodes(console.server), _nodes(console.viewer.client)
    scene.select_component("C")
    # The console's own copy of C, in the selected colour, shadows the shared (neutral) mesh.
    assert own["/appliance/components/C"].color == SELECTED_COMPONENT_RGB
    assert shared["/appliance/components/C"].color == COMPONENT_RGB
    assert "/appliance/components/A" not in own
    described = next(c for c in appliance.components if c.name == "C").description
    assert described in scene.component_markdown.content
    view = scene.focus_view()
    assert np.linalg.norm(np.subtract(view.position, view.look_at)) < 0.5  # close on C
    bounds_centre = shared["/appliance/components/C"].vertices.astype(float)
    centre_vis = console.scene.vis_T_object("C") @ np.append(
        (bounds_centre.min(0) + bounds_centre.max(0)) / 2, 1.0
    )
    np.testing.assert_allclose(view.look_at, centre_vis[:3], atol=1e-5)
    scene.select_component("A")
    assert "/appliance/components/C" not in own and "/appliance/components/A" in own
    assert shared["/appliance/components/C"].color == COMPONENT_RGB


def test_component_selection_and_replacement(console, at_set) -> None:
    scene = console.panel
    console.selected.clear()
    scene.component_dropdown.value = "C"
    assert console.selected == ["C"]
    scene.select_component("A")
    assert console.selected == ["C"] and scene.component_dropdown.value == "A"
    _show(console, "B", at_set)
    other = dataclasses.replace(at_set, component="A")
    _show(console, "A", other)
    names = _nodes(console.viewer.client)
    assert "/ats/A/palm" in names and "/ats/B/palm" not in names
    assert "/ats/A/palm" not in _nodes(console.server)  # this console's ghosts only
    with pytest.raises(OperatorUiError, match="not 'C'"):
        _show(console, "C", at_set)
    _show(console, "B", None)
    assert scene.ghosts.handles == {}
    console.scene.notify("new ATs for C")
    console.scene.set_details("**C-1** d_h 0.01 m")
    assert console.scene.details_markdown.content == "**C-1** d_h 0.01 m"


def test_each_console_gets_its_own_panel_freed_when_it_disconnects(console, at_set) -> None:
    """A second console: its own panel and ghosts, independent of the first; gone (and no
    longer drawn into) once it disconnects. The server's scene holds no ghosts."""
    scene = console.scene
    with Viewer(console.server) as second:
        wait_for(lambda: scene.panel(second.client_id) is not None, what="the second panel")
        panel = scene.panel(second.client_id)
        assert panel is not console.panel and panel.client_id == second.client_id
        assert len(scene.panels()) == 2
        _show(console, "B", at_set)  # the first console shows B
        other = dataclasses.replace(at_set, component="A")
        panel.show_ats("A", scene.vis_T_object("A"), other)  # the second A
        assert console.panel.component == "B" and panel.component == "A"
        assert "/ats/B/palm" in _nodes(console.viewer.client)
        assert "/ats/A/palm" not in _nodes(console.viewer.client)
        assert "/ats/A/palm" in _nodes(second.client)
        assert "/ats/B/palm" not in _nodes(second.client)
        assert not any(name.startswith("/ats/") for name in _nodes(console.server))
    wait_for(lambda: scene.panel(second.client_id) is None, what="the panel to be freed")
    assert panel.closed and scene.panels() == [console.panel]
    panel.show_ats("B", scene.vis_T_object("B"), at_set)  # late updates are dropped
    assert panel.ghosts.handles == {}


def test_a_console_less_panel_is_drawn_for_every_console_and_removed(console, at_set) -> None:
    scene = console.scene
    panel = scene.open_panel(console.server)
    try:
        assert panel.client_id is None and panel in scene.panels()
        panel.show_ats("B", scene.vis_T_object("B"), at_set)
        assert "/ats/B/palm" in _nodes(console.server)
    finally:
        scene.close_panel(panel)
    assert panel not in scene.panels() and "/ats/B/palm" not in _nodes(console.server)


def test_robot_updates_fast_and_places_the_hand_at_tool0(console, cell) -> None:
    scene = console.scene
    rng = np.random.default_rng(1)
    home = np.array(cell.home_arm_positions)
    started = time.perf_counter()
    for _ in range(20):
        vis_T_palm = scene.update_robot(home + rng.uniform(-0.2, 0.2, 7), rng.integers(0, 1500, 7))
    assert time.perf_counter() - started < 1.0
    hand = _nodes(console.server)["/robot/hand"]  # the fingers hang from the palm's frame
    np.testing.assert_allclose(hand.position, vis_T_palm[:3, 3], atol=1e-6)
    palm = _nodes(console.server)["/robot/hand/palm"]
    np.testing.assert_allclose(palm.position, [0, 0, 0], atol=1e-6)
    robot = [
        h
        for n, h in _nodes(console.server).items()
        if n.startswith(("/robot/arm/", "/robot/hand/"))
    ]
    assert robot and all(len(set(h.color)) == 1 for h in robot)  # greys: no ghost hue
    # Only what changed is sent: an arm move with the same pulses leaves the fingers alone.
    robot = scene.robot
    sent = []
    original = robot._send
    robot._send = lambda handles, poses: sent.append(original(handles, poses)) or sent[-1]
    try:
        pulses = (100, 200, 300, 400, 500, 600, 700)
        scene.update_robot(home, pulses)
        sent.clear()
        scene.update_robot(home + 0.05, pulses)
        assert len(sent) == 2 and sent[1] == 1  # the arm's links and the hand's frame
        assert 0 < sent[0] <= len(robot.arm_handles)
        scene.update_robot(home + 0.05, (900,) + pulses[1:])
        assert sent[2:4] == [0, 0]  # the arm did not move
        assert len(sent) == 5 and 0 < sent[4] < len(robot.hand_handles)  # one finger moved
    finally:
        robot._send = original
    with pytest.raises(ValueError, match="7 hand pulses"):
        scene.update_robot(home, [0] * 6)


def test_a_set_without_ats_shows_its_failed_caging_grasps_grey_on_request(console, at_set) -> None:
    from operator_ui.ghost_style import NOT_HOLDING_RGB, NOT_HOLDING_TEXT

    panel = console.panel
    failed = tuple(
        dataclasses.replace(t, validation=dataclasses.replace(t.validation, extracted=False))
        for t in at_set.templates[:2]
    )
    empty = dataclasses.replace(at_set, templates=(), not_holding=failed)
    _show(console, "B", empty)
    assert _instances(panel) == 0 and not panel.not_holding.handles  # nothing until asked
    assert not panel.controls.not_holding_checkbox.disabled
    panel.controls.not_holding_checkbox.value = True
    panel._show_not_holding()  # what the checkbox's update runs
    handles = panel.not_holding.handles
    assert set(handles) == set(ALL_LINK_NAMES)
    palm = handles["palm"]
    assert palm.name == "/not_holding/B/palm" and palm.batched_positions.shape[0] == len(failed)
    assert np.all(palm.batched_colors == np.array(NOT_HOLDING_RGB))
    labels = [h.text for h in panel.not_holding.labels]
    assert len(labels) == len(failed) and all(NOT_HOLDING_TEXT in text for text in labels)
    before = list(console.clicks)
    _click(palm, 0)
    assert console.clicks == before  # never a target
    _show(console, "B", at_set)  # a set with ATs: nothing of the kind
    assert panel.controls.not_holding_checkbox.disabled and not panel.not_holding.handles
    panel.controls.not_holding_checkbox.value = False
