"""The console's views in a real browser (software WebGL): nothing covers the E-STOP, the enable
button or the status line (viser's software-renderer notice is replaced by a note in the
panel) at 1280x800 and 1024x768; F puts this console's camera in the hand-follow view with the
arm faded, O takes it back to the operator view and ends the following."""

from __future__ import annotations

import time

import numpy as np
import pytest

from operator_ui.camera_presets import hand_follow_view
from operator_ui.hand_follow import ARM_FADED_OPACITY
from tests.browser.conftest import RunningConsole

SAFETY_CONTROLS = ("#atconsole-estop", "#atconsole-enable", "#atconsole-safety-msg")

# Every point of a 5 x 3 grid over the element's rectangle must hit the element itself (or a
# child of it): anything else drawn there covers it.
_COVERED_POINTS = """(selector) => {
  const element = document.querySelector(selector);
  if (element === null) return ["missing"];
  const r = element.getBoundingClientRect();
  if (r.width === 0 || r.height === 0) return [];
  const covered = [];
  for (let i = 0; i < 5; i++) {
    for (let j = 0; j < 3; j++) {
      const x = r.left + (i + 0.5) * r.width / 5, y = r.top + (j + 0.5) * r.height / 3;
      const hit = document.elementFromPoint(x, y);
      if (hit !== element && !element.contains(hit)) {
        covered.push(`${x.toFixed(0)},${y.toFixed(0)}: ${hit && hit.outerHTML.slice(0, 80)}`);
      }
    }
  }
  return covered;
}"""


def _wait(predicate, timeout: float = 30.0, what: str = "condition"):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)


def _open(browser, url: str, viewport: dict):
    page = browser.new_page(viewport=viewport)
    page.goto(f"{url}/")
    page.get_by_text("Connected").wait_for(timeout=60_000)
    page.locator("#atconsole-estop").wait_for(timeout=60_000)
    page.get_by_role("button", name="Hand follow").wait_for(timeout=60_000)
    return page


@pytest.mark.parametrize("size", [(1280, 800), (1024, 768)])
def test_nothing_covers_the_safety_controls(
    running_console: RunningConsole, browser, size: tuple[int, int]
) -> None:
    page = _open(browser, running_console.url, {"width": size[0], "height": size[1]})
    try:
        # viser raises its notice once it has probed WebGL; the page hides it when it appears.
        page.wait_for_function(
            "document.documentElement.dataset.atconsoleSoftwareNoticeHidden === 'true'",
            timeout=60_000,
        )
        assert page.locator(".atconsole-render-note").is_visible()
        assert page.get_by_text("Software WebGL rendering detected").is_visible() is False
        for selector in ("#atconsole-estop", "#atconsole-enable"):
            box = page.locator(selector).bounding_box()
            assert box is not None and box["width"] > 0, selector
            assert box["x"] + box["width"] <= size[0] and box["y"] + box["height"] <= size[1]
        for selector in SAFETY_CONTROLS:
            assert page.evaluate(_COVERED_POINTS, selector) == [], selector
    finally:
        page.close()


def _client(running_console: RunningConsole):
    following = running_console.console.scene.hand_follow.following
    return running_console.console.viser.get_clients().get(following[0]) if following else None


def test_hand_follow_by_key_and_back(running_console: RunningConsole, browser) -> None:
    http, console = running_console.http, running_console.console
    component = next(c for c in http.get("/api/components").json() if c["name"] == "A")
    at = http.get(f"/api/components/{component['id']}/ats").json()[0]
    assert http.put("/api/lock", json={"at_id": at["id"], "confirm_unreachable": True}).is_success
    _wait(lambda: console.scene.locked == at["key"], what="the lock")
    page = _open(browser, running_console.url, {"width": 1280, "height": 800})
    try:
        page.keyboard.press("f")
        client = _wait(lambda: _client(running_console), what="the console to follow the hand")
        assert console.scene.hand_follow.faded
        assert all(h.opacity == ARM_FADED_OPACITY for h in console.scene.robot.arm_handles)
        target = console.targets.locked.vis_T_palm
        expected = hand_follow_view(console.scene.robot.vis_T_palm, target)
        _wait(
            lambda: np.linalg.norm(client.camera.look_at - expected.look_at) < 0.02,
            what="the camera on the hand and the target",
        )
        # It looks along the approach (the target palm's z), a little down.
        view = np.asarray(client.camera.look_at) - np.asarray(client.camera.position)
        assert float(view @ target[:3, 2]) / np.linalg.norm(view) > 0.8

        page.keyboard.press("o")
        operator = console.scene.views["Operator view"]
        _wait(
            lambda: np.linalg.norm(client.camera.position - operator.position) < 0.02,
            what="the operator view",
        )
        _wait(lambda: not console.scene.hand_follow.following, what="the following to end")
        assert not console.scene.hand_follow.faded
        assert all(h.opacity is None for h in console.scene.robot.arm_handles)
    finally:
        http.delete("/api/lock")
        page.close()
