"""The console in a real browser: ghosts on screen, click-to-lock, each page's own component
choice under one shared lock, upload with live progress, and what a page of another origin
cannot do."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import trimesh
from PIL import Image

from operator_ui.component_panel import ComponentPanel
from operator_ui.ghost_controls import DEFAULT_TOP_N
from tests.browser.conftest import RunningConsole
from tests.server.conftest import JOB_TIMEOUT_S, take_control
from tests.support.chromium import VIEWPORT
from tests.support.scene_projection import palm_center, project

SCENE_SETTLE_MS = 6000  # software WebGL: first frames take a few seconds


class OneGhost(NamedTuple):
    """A page showing one ghost: its AT key, the pixel of its palm and the page's panel."""

    page: Any
    key: str
    x: float
    y: float
    panel: ComponentPanel


class OpenConsole(NamedTuple):
    """A page on the console: its viser client and that client's own component panel."""

    page: Any
    client: Any
    panel: ComponentPanel


def _open_console(browser, url: str):
    page = browser.new_page(viewport=VIEWPORT)
    page.goto(f"{url}/")
    page.get_by_text("Connected").wait_for(timeout=30_000)
    page.wait_for_timeout(SCENE_SETTLE_MS)
    return page


def open_console(running_console: RunningConsole, browser) -> OpenConsole:
    """A new page, once its client's panel is drawn (the pages closed before may still be
    disconnecting: the new client is the one that was not there before)."""
    viser, scene = running_console.console.viser, running_console.console.scene
    before = set(viser.get_clients())
    page = _open_console(browser, running_console.url)
    deadline = time.monotonic() + 30.0
    while not (new := set(viser.get_clients()) - before):
        assert time.monotonic() < deadline, "the page's viser client did not connect"
        time.sleep(0.05)
    (client_id,) = new
    while (panel := scene.panel(client_id)) is None or not panel.drawn.is_set():
        assert time.monotonic() < deadline, "the page's component panel was not drawn"
        time.sleep(0.05)
    return OpenConsole(page, viser.get_clients()[client_id], panel)


def _hue_pixels(png: Path) -> tuple[int, int]:
    """Counts of strongly red and strongly blue pixels (ghost colours) in a screenshot."""
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    red = (r > 150) & (r > g + 60) & (r > b + 60)
    blue = (b > 150) & (b > r + 60) & (b > g + 30)
    return int(red.sum()), int(blue.sum())


def test_console_shows_colour_graded_ghosts(
    running_console: RunningConsole, browser, tmp_path: Path
) -> None:
    console = running_console.console
    console.targets.set_lock(None, "test")
    console.targets.select_component("B")
    page, client, panel = open_console(running_console, browser)  # through the app's origin
    try:
        panel.controls.top_n_slider.value = panel.controls.top_n_slider.max  # all, best to worst
        shown = panel.ghosts.shown_ids
        assert len(shown) >= 2
        target = console.scene.vis_T_object("B")[:3, 3]
        client.camera.look_at = tuple(target)
        client.camera.position = tuple(target + np.array([-0.25, -0.25, 0.3]))
        shot = tmp_path / "console.png"
        # The #1 ghost is red and the last blue: both colours are on screen (once the page
        # has drawn the camera just set: under software WebGL that can take seconds).
        deadline = time.monotonic() + 30.0
        while True:
            page.screenshot(path=str(shot))
            red, blue = _hue_pixels(shot)
            if (red > 200 and blue > 200) or time.monotonic() > deadline:
                break
            page.wait_for_timeout(500)
        assert red > 200 and blue > 200, (red, blue)
        # The legend names the metric; the panel counts the reachable ATs.
        page.get_by_text("Colour: rank in the set (red #1 → blue last)").wait_for(timeout=5000)
        page.get_by_text("Reachable:").first.wait_for(timeout=30_000)
    finally:
        page.close()


def click_until(page, x: float, y: float, reached: Callable[[], bool], tries: int = 10) -> None:
    """Click at (x, y) until the server has seen the click (`reached`, polled up to 5 s per
    click). Under software WebGL the page may not yet draw the camera the test just set, and
    a click then misses the ghost; a click the server saw is never repeated."""
    for _ in range(tries):
        page.mouse.click(x, y)
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline:
            if reached():
                return
            time.sleep(0.02)
    raise AssertionError(f"{tries} clicks at ({x:.0f}, {y:.0f}) did not reach the server")


@contextmanager
def one_ghost_in_view(running_console: RunningConsole, browser) -> Iterator[OneGhost]:
    """A page on B, unlocked, with only its best ghost drawn (the pointer target is then
    unambiguous) and the page's camera 0.5 m from that ghost's palm."""
    console = running_console.console
    console.targets.set_lock(None, "test")
    console.targets.select_component("B")
    page, client, panel = open_console(running_console, browser)
    try:
        panel.controls.top_n_slider.value = 1  # this page's Ghosts panel only
        key = panel.ghosts.shown_ids[0]
        center = palm_center(console, panel, key)
        client.camera.position = tuple(center + np.array([-0.2, -0.2, 0.35]))
        client.camera.look_at = tuple(center)
        yield OneGhost(page, key, *project(client, center), panel)
    finally:
        page.close()


def test_click_on_a_ghost_locks_it_in_page_and_api(
    running_console: RunningConsole, browser
) -> None:
    console = running_console.console
    with one_ghost_in_view(running_console, browser) as (page, key, x, y, panel):
        details = console.scene.details_markdown
        if key in panel.ghosts.unreachable:
            # The arm cannot reach it in the cell: the first click says why and locks nothing.
            click_until(page, x, y, lambda: f"{key} is not reachable" in details.content)
            page.get_by_text(f"{key} is not reachable").wait_for(timeout=30_000)
            assert running_console.http.get("/api/lock").json()["at_id"] is None
        click_until(page, x, y, lambda: panel.ghosts.locked == key)
        page.get_by_text(f"Locked target: {key}").wait_for(timeout=30_000)
        lock = running_console.http.get("/api/lock").json()
        assert lock["at_key"] == key and lock["locked_by"] == "console"
        assert panel.ghosts.locked == key and console.scene.locked == key
        # Only the locked ghost is drawn, with its approach path and pre-grasp pose.
        assert panel.ghosts.shown_ids == (key,)
        assert {h.batched_positions.shape[0] for h in panel.ghosts.handles.values()} == {1}
        nodes = console.viser.scene._handle_from_node_name
        assert "/target/approach/path" in nodes and "/target/approach/pregrasp" in nodes
        # Unlock over the API: the page follows.
        running_console.http.delete("/api/lock")
        page.get_by_text("No target locked.").wait_for(timeout=30_000)
        assert "/target/approach/path" not in console.viser.scene._handle_from_node_name


def test_default_view_shows_the_best_three_and_describes_the_part(
    running_console: RunningConsole, browser
) -> None:
    console = running_console.console
    console.targets.set_lock(None, "test")
    console.targets.select_component("B")
    page, client, panel = open_console(running_console, browser)
    try:
        count = len(panel.at_set.templates)
        assert len(panel.ghosts.shown_ids) == min(DEFAULT_TOP_N, count)
        description = console.scene.appliance_view.components["B"].description
        page.get_by_text(description).first.wait_for(timeout=30_000)  # the Component panel
        page.get_by_role("button", name="Top", exact=True).click()
        top = console.scene.views["Top"]
        deadline = time.monotonic() + 10
        while np.linalg.norm(np.subtract(client.camera.position, top.position)) > 0.02:
            assert time.monotonic() < deadline, "the Top preset did not move this console's camera"
            time.sleep(0.1)
    finally:
        page.close()


def _choose(page, name: str) -> None:
    """Pick component `name` in the page's own Component dropdown."""
    page.get_by_label("Component", exact=True).click()
    page.get_by_role("option", name=name, exact=True).click()


def _wait(condition: Callable[[], bool], what: str, timeout_s: float = 30.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _drawn(client, name: str) -> bool:
    """Whether `client`'s own scene holds ghosts of component `name` (their palm batch)."""
    return f"/ats/{name}/palm" in client.scene._handle_from_node_name


def test_two_pages_choose_components_apart_and_share_the_lock(
    running_console: RunningConsole, browser
) -> None:
    console, http = running_console.console, running_console.http
    console.targets.set_lock(None, "test")
    console.targets.select_component("B")
    first = open_console(running_console, browser)
    second = open_console(running_console, browser)
    try:
        assert first.panel is not second.panel
        assert first.panel.component == second.panel.component == "B"
        # Page 2 picks A in its dropdown: page 1 stays on B (its dropdown, panel and ghosts).
        _choose(second.page, "A")
        _wait(lambda: second.panel.component == "A", "page 2's panel to show A")
        assert second.page.get_by_label("Component", exact=True).input_value() == "A"
        assert first.page.get_by_label("Component", exact=True).input_value() == "B"
        assert first.panel.component == "B" and _drawn(first.client, "B")
        assert not _drawn(second.client, "B")
        assert http.get("/api/health").json()["selected"] == "B"  # the default did not move
        # And the other way round: page 1 picks C, page 2 goes back to B.
        _choose(first.page, "C")
        _choose(second.page, "B")
        _wait(lambda: (first.panel.component, second.panel.component) == ("C", "B"), "C, B")
        assert first.page.get_by_label("Component", exact=True).input_value() == "C"
        assert second.page.get_by_label("Component", exact=True).input_value() == "B"
        assert _drawn(second.client, "B") and not _drawn(first.client, "B")
        # Page 2 locks its best AT of B (Next AT; a second press confirms an unreachable one).
        best = second.panel.ghosts.ranked_ids()[0]
        next_at = second.page.get_by_role("button", name="Next AT", exact=True)
        next_at.click()
        if best in second.panel.ghosts.unreachable:
            second.page.get_by_text(f"{best} is not reachable").wait_for(timeout=30_000)
            next_at.click()
        _wait(lambda: http.get("/api/lock").json()["at_key"] == best, "the lock")
        # Page 1, still on C, sees the lock: the shared Target panel and approach path.
        first.page.get_by_text(f"Locked target: {best}").wait_for(timeout=30_000)
        second.page.get_by_text(f"Locked target: {best}").wait_for(timeout=30_000)
        assert first.panel.component == "C" and first.panel.ghosts.locked is None
        assert second.panel.ghosts.locked == best
        assert "/target/approach/path" in console.viser.scene._handle_from_node_name
        # On B, page 1 draws the locked ghost too.
        _choose(first.page, "B")
        _wait(lambda: first.panel.ghosts.locked == best, "page 1 to draw the lock")
        assert first.panel.ghosts.shown_ids == (best,)
        # Unlocked over the API: both pages follow.
        http.delete("/api/lock")
        for page in (first.page, second.page):
            page.get_by_text("No target locked.").wait_for(timeout=30_000)
    finally:
        http.delete("/api/lock")
        first.page.close()
        second.page.close()
    _wait(
        lambda: {first.panel.client_id, second.panel.client_id}.isdisjoint(
            p.client_id for p in console.scene.panels()
        ),
        "the closed pages' panels to be freed",
    )
    assert first.panel.closed and second.panel.closed


def test_upload_shows_progress_and_new_ats_reach_an_open_console(
    running_console: RunningConsole, browser, tmp_path: Path
) -> None:
    mesh = tmp_path / "relay_block.bin"  # the name says nothing: the format is sniffed
    trimesh.creation.box((0.05, 0.035, 0.045)).export(mesh, file_type="stl")
    watcher = _open_console(browser, running_console.url)
    form = browser.new_page(viewport=VIEWPORT)
    try:
        form.goto(f"{running_console.url}/upload")
        form.set_input_files("#mesh", str(mesh))
        form.fill("#name", "relay block")
        form.select_option("#units", "m")
        form.fill("#mass", "0.25")
        form.fill("input[name=pos_x]", "0.17")
        form.fill("input[name=pos_y]", "-0.05")
        form.fill("input[name=pos_z]", "0.24")
        form.click("#submit")
        # The job's own time depends on the machine's load (bench_console.py measures it):
        # these bounds only stop a run that hangs.
        job_ms = JOB_TIMEOUT_S * 1000
        form.locator("#job-status").filter(has_text="trials").wait_for(timeout=job_ms)
        form.locator("#job-result").filter(has_text="ATs are in the console").wait_for(
            timeout=job_ms
        )
        # The open console was told and shows the new component's ATs without a reload.
        watcher.get_by_text("new ATs for component relay block").wait_for(timeout=60_000)
        components = running_console.http.get("/api/components").json()
        new = next(c for c in components if c["name"] == "relay block")
        ats = running_console.http.get(f"/api/components/{new['id']}/ats").json()
        assert len(ats) >= 1
    finally:
        form.close()
        watcher.close()


def test_upload_preview_shows_the_part_and_says_what_it_cuts_into(
    running_console: RunningConsole, browser, tmp_path: Path
) -> None:
    mesh = tmp_path / "probe.stl"
    trimesh.creation.box((0.04, 0.04, 0.04)).export(mesh)
    console = running_console.console
    form = browser.new_page(viewport=VIEWPORT)
    try:
        form.goto(f"{running_console.url}/upload")
        form.click("#preview-button")  # no file yet
        form.locator("#preview.bad").filter(has_text="Choose a mesh file").wait_for(timeout=5000)
        form.set_input_files("#mesh", str(mesh))
        form.fill("#name", "probe block")
        form.select_option("#units", "m")
        for axis, value in zip("xyz", ("0.14", "-0.19", "0.2"), strict=True):
            form.fill(f"input[name=pos_{axis}]", value)  # through the front wall
        form.click("#preview-button")
        refused = form.locator("#preview.bad").filter(has_text="overlaps")
        refused.wait_for(timeout=30_000)
        assert "casing_front" in refused.inner_text()
        nodes = console.viser.scene._handle_from_node_name
        assert "/upload/preview" in nodes and "/upload/frame" in nodes  # shown, with the axes
        np.testing.assert_allclose(
            nodes["/upload/preview"].position,
            console.scene.appliance_view.vis_T(np.eye(4))[:3, :3] @ [0.14, -0.19, 0.2]
            + console.scene.appliance_view.vis_T(np.eye(4))[:3, 3],
            atol=1e-6,
        )
        for axis, value in zip("xyz", ("0.17", "0.08", "0.25"), strict=True):
            form.fill(f"input[name=pos_{axis}]", value)  # in the open bay, clear of any upload
        form.click("#preview-button")
        form.locator("#preview.good").filter(has_text="fits:").wait_for(timeout=30_000)
        names = {c["name"] for c in running_console.http.get("/api/components").json()}
        assert "probe block" not in names  # a preview stores nothing
    finally:
        console.scene.appliance_view.clear_preview()
        form.close()


def test_upload_form_shows_the_reason_of_a_rejection(
    running_console: RunningConsole, browser, tmp_path: Path
) -> None:
    bad = tmp_path / "part.stl"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n" + b"\x00" * 200)
    form = browser.new_page(viewport=VIEWPORT)
    try:
        form.goto(f"{running_console.url}/upload")
        form.set_input_files("#mesh", str(bad))
        form.fill("#name", "not a mesh")
        form.click("#submit")
        form.locator("#error").filter(has_text="unrecognised mesh format").wait_for(timeout=30_000)
    finally:
        form.close()


def test_teleoperation_panel_starts_enables_and_stops_the_loop(
    running_console: RunningConsole, browser
) -> None:
    http = running_console.http
    page = _open_console(browser, running_console.url)
    try:
        page.get_by_role("button", name="Take control").click()
        page.get_by_text("Control: you.").wait_for(timeout=30_000)
        page.get_by_role("button", name="Start teleoperation").click()
        page.get_by_text("Holding (deadman).").wait_for(timeout=30_000)
        page.locator("#atconsole-enable").hover()
        page.mouse.down()  # hold-to-run: held while pressed
        page.get_by_text("Following the operator.").wait_for(timeout=30_000)
        assert http.get("/api/teleop").json()["hand_commands"] > 0
        page.mouse.up()
        page.get_by_text("Holding (deadman).").wait_for(timeout=30_000)
        page.get_by_role("button", name="E-STOP", exact=True).click()
        page.locator("#atconsole-safety-msg").filter(has_text="E-STOP latched").wait_for(
            timeout=30_000
        )
        status = http.get("/api/teleop").json()
        assert status["estop_latched"] and not status["deadman"]
        page.get_by_role("button", name="Re-arm e-stop").click()
        page.get_by_text("Holding (deadman).").wait_for(timeout=30_000)
    finally:
        http.post("/api/teleop/stop")
        page.close()


def test_upload_form_says_why_a_part_got_no_ats(
    running_console: RunningConsole, browser, tmp_path: Path
) -> None:
    mesh = tmp_path / "corner.stl"
    trimesh.creation.box((0.05, 0.04, 0.03)).export(mesh)
    form = browser.new_page(viewport=VIEWPORT)
    try:
        form.goto(f"{running_console.url}/upload")
        form.set_input_files("#mesh", str(mesh))
        form.fill("#name", "corner block")
        form.select_option("#units", "m")
        for axis, value in zip("xyz", ("0.228", "0.163", "0.0165"), strict=True):
            form.fill(f"input[name=pos_{axis}]", value)  # into the housing's corner
        form.click("#submit")
        result = form.locator("#job-result.bad").filter(has_text="no room for the fingers")
        result.wait_for(timeout=JOB_TIMEOUT_S * 1000)  # a hang guard: the job waits its turn
        assert "mm from the walls" in result.inner_text()
    finally:
        form.close()


class _ForeignSite:
    """A page on another port of 127.0.0.1 (same site, other origin) that tries the console."""

    def __init__(self, console_url: str) -> None:
        import http.server

        page = f"""<!doctype html><title>start</title><script>
const ws = new WebSocket("{console_url.replace("http", "ws")}/viewer");
ws.onopen = () => {{ document.title = "ws open"; }};
ws.onclose = () => {{ if (document.title !== "ws open") document.title = "ws refused"; }};
fetch("{console_url}/api/teleop/stop", {{method: "POST", mode: "no-cors"}})
  .then(() => {{ document.body.dataset.posted = "1"; }});
</script><body></body>""".encode()

        class Handler(http.server.BaseHTTPRequestHandler):
            def do_GET(self) -> None:  # noqa: N802 (the stdlib's name)
                self.send_response(200)
                self.send_header("Content-Type", "text/html")
                self.end_headers()
                self.wfile.write(page)

            def log_message(self, *args: object) -> None:
                return None

        self.server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), Handler)
        self.url = f"http://127.0.0.1:{self.server.server_address[1]}/"
        self.thread = threading.Thread(target=self.server.serve_forever, daemon=True)
        self.thread.start()

    def close(self) -> None:
        self.server.shutdown()
        self.server.server_close()


def test_a_page_on_another_port_can_neither_open_the_viewer_nor_stop_teleoperation(
    running_console: RunningConsole, browser, caplog
) -> None:
    http = running_console.http
    holder = take_control(http, "test")  # the API holds it
    assert http.post("/api/teleop/start", headers=holder).status_code == 200
    site = _ForeignSite(running_console.url)
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(site.url)
        page.wait_for_function("document.title === 'ws refused'", timeout=15_000)
        page.wait_for_function("document.body.dataset.posted === '1'", timeout=15_000)
        time.sleep(0.5)
        assert http.get("/api/teleop").json()["running"]  # the cross-site POST was refused
        refusals = [r.getMessage() for r in caplog.records if r.name == "server.web.same_origin"]
        assert any(m.startswith("refused POST /api/teleop/stop: Origin") for m in refusals)
        assert any(m.startswith("refused WEBSOCKET /viewer: Origin") for m in refusals)
    finally:
        page.close()
        site.close()
        http.post("/api/teleop/stop")
        http.delete("/api/control", headers=holder)
