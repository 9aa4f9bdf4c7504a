"""A click locks the ghost drawn under the cursor. A's top 3 ghosts overlap (their palms are
millimetres apart); with colour by rank #1 is red, #2 green and #3 blue, so a screenshot says
which ghost is drawn at each pixel. For each of them the test clicks a pixel where that ghost's
colour is drawn (the one nearest its palm's projected centre, well inside a patch of it) and
checks that the click locked that ghost."""

from __future__ import annotations

import colorsys
import time
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from PIL import Image
from scipy.ndimage import binary_erosion

from tests.browser.conftest import RunningConsole
from tests.browser.test_console_browser import click_until, open_console
from tests.support.scene_projection import palm_center, project

LOOK_BACK_M = 0.25  # the camera behind the best ghost's palm, along its approach
HUE_TOLERANCE = 0.1  # of the hue circle; the three ghosts' hues are 1/3 apart
MIN_SATURATION = 0.3  # lit ghost colours stay above it; the grey housing and parts are below
PATCH = 9  # px: the clicked pixel is this deep inside its ghost's colour
PANEL_LEFT = 860  # px: the side panel (its colour bar included) is right of this


def _pixels_of(shot: Path, hue: float) -> NDArray[np.bool_]:
    """Mask of the pixels drawn in a colour of `hue`, eroded so that each lies well inside."""
    hsv = np.asarray(Image.open(shot).convert("RGB").convert("HSV")).astype(float) / 255.0
    distance = np.abs(hsv[..., 0] - hue)
    distance = np.minimum(distance, 1.0 - distance)
    mask = (distance <= HUE_TOLERANCE) & (hsv[..., 1] >= MIN_SATURATION) & (hsv[..., 2] > 0.25)
    mask[:, PANEL_LEFT:] = False
    mask[:100, :] = False  # the safety bar and the status strip
    return binary_erosion(mask, structure=np.ones((PATCH, PATCH), dtype=bool))


def _nearest(mask: NDArray[np.bool_], x: float, y: float) -> tuple[float, float] | None:
    ys, xs = np.nonzero(mask)
    if len(xs) == 0:
        return None
    k = int(np.argmin((xs - x) ** 2 + (ys - y) ** 2))
    return float(xs[k]), float(ys[k])


def test_a_click_locks_the_ghost_drawn_under_the_cursor(
    running_console: RunningConsole, browser, tmp_path: Path
) -> None:
    console = running_console.console
    console.targets.set_lock(None, "test")
    console.targets.select_component("A")
    page, client, panel = open_console(running_console, browser)
    try:
        shown = panel.ghosts.shown_ids
        assert len(shown) == 3, shown
        assert not panel.ghosts.unreachable & set(shown), "A's top 3 are reachable in the cell"
        (handle, *_) = panel.ghosts.handles.values()  # every link batch has the same colours
        colours = np.asarray(handle.batched_colors, dtype=float) / 255.0
        hues = {key: colorsys.rgb_to_hsv(*c)[0] for key, c in zip(shown, colours, strict=True)}
        assert sorted(round(h, 2) for h in hues.values()) == [0.0, 0.33, 0.67], hues
        best = panel.ghosts.template(shown[0])
        vis_T_palm = console.scene.vis_T_object("A") @ best.object_T_palm
        center = palm_center(console, panel, shown[0])
        client.camera.position = tuple(
            center - LOOK_BACK_M * vis_T_palm[:3, 2] + 0.03 * vis_T_palm[:3, 0]
        )
        client.camera.look_at = tuple(center)
        for key in shown:
            x0, y0 = project(client, palm_center(console, panel, key))
            target = None
            deadline = time.monotonic() + 30
            while target is None:  # until the page draws the camera and the ghosts
                assert time.monotonic() < deadline, f"{key}'s colour is drawn nowhere"
                page.wait_for_timeout(500)
                shot = tmp_path / f"{key}.png"
                page.screenshot(path=str(shot))
                target = _nearest(_pixels_of(shot, hues[key]), x0, y0)
            x, y = target
            click_until(page, x, y, lambda: panel.ghosts.locked is not None)
            assert panel.ghosts.locked == key, (key, (x, y), panel.ghosts.locked)
            assert running_console.http.get("/api/lock").json()["at_key"] == key
            running_console.http.delete("/api/lock")
            page.get_by_text("No target locked.").wait_for(timeout=30_000)
            deadline = time.monotonic() + 20
            while panel.ghosts.shown_ids != shown:
                assert time.monotonic() < deadline, "the top 3 were not drawn again"
                time.sleep(0.1)
    finally:
        page.close()
        console.targets.set_lock(None, "test")
