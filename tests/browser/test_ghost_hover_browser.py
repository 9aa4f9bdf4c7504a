"""Hovering a ghost in a real browser highlights it (viser outlines a clickable mesh under the
pointer in yellow); the pointer elsewhere draws no highlight."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
from PIL import Image

from tests.browser.conftest import RunningConsole
from tests.browser.test_console_browser import one_ghost_in_view
from tests.support.chromium import VIEWPORT

HALF_CROP = 90  # px around the ghost's projected palm


def _yellow_pixels(png: Path, x: float, y: float) -> int:
    """Strongly yellow pixels (the hover outline, 0xfbff00) near (x, y)."""
    rgb = np.asarray(Image.open(png).convert("RGB")).astype(int)
    top, left = max(0, int(y) - HALF_CROP), max(0, int(x) - HALF_CROP)
    crop = rgb[top : int(y) + HALF_CROP, left : int(x) + HALF_CROP]
    r, g, b = crop[..., 0], crop[..., 1], crop[..., 2]
    return int(((r > 190) & (g > 190) & (b < 110)).sum())


def _count_until(page, shot: Path, x: float, y: float, done, timeout_s: float = 30.0) -> int:
    deadline = time.monotonic() + timeout_s
    while True:
        page.screenshot(path=str(shot))
        count = _yellow_pixels(shot, x, y)
        if done(count) or time.monotonic() > deadline:
            return count
        page.wait_for_timeout(300)


def test_hovering_a_ghost_outlines_it(
    running_console: RunningConsole, browser, tmp_path: Path
) -> None:
    with one_ghost_in_view(running_console, browser) as (page, key, x, y, _):
        assert 0 < x < VIEWPORT["width"] and 0 < y < VIEWPORT["height"]
        shot = tmp_path / "hover.png"
        page.mouse.move(5, VIEWPORT["height"] - 5)  # away from every ghost
        page.wait_for_timeout(1500)  # the page draws the camera just set
        away = _count_until(page, shot, x, y, lambda n: n < 50, timeout_s=10.0)
        assert away < 50, f"{away} yellow pixels near the ghost before any hover"
        # The pointer on the ghost: the outline appears (software WebGL may take seconds to
        # draw the camera just set, so the pointer is moved again until it does).
        hovered = 0
        deadline = time.monotonic() + 45.0
        while hovered < 300 and time.monotonic() < deadline:
            page.mouse.move(x + 1, y + 1)
            page.mouse.move(x, y)
            hovered = _count_until(page, shot, x, y, lambda n: n >= 300, timeout_s=5.0)
        assert hovered >= 300, f"only {hovered} yellow pixels near the hovered ghost"
        page.mouse.move(5, VIEWPORT["height"] - 5)
        left = _count_until(page, shot, x, y, lambda n: n < 50, timeout_s=15.0)
        assert left < 50, f"{left} yellow pixels remain after the pointer left"
