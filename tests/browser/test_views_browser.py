"""The console's views in a real browser (software WebGL): nothing covers the E-STOP, the enable
button or the status line (viser's software-renderer notice is replaced by a note in the
panel) at 1280x800 and 1024x768; F puts this console's camera in the hand-follow view with the
arm hidden, O takes it back to the operator view and ends the following."""

from __future__ import annotations

import time

import numpy as np
import pytest

from operator_ui.camera_presets import hand_follow_view
from tests.browser.conftest import RunningConsole

SAFETY_CONTROLS = ("#atconsole-estop", "#atconsole-enable", "#atconsole-safety-msg")

# Every point of a 5 x 3 grid over the element's rectangle must hit the element itself (or a
# child of it): anything else drawn there covers it.
COVERED_POINTS = """(selector) => {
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
            assert page.evaluate(COVERED_POINTS, selector) == [], selector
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
        assert console.scene.hand_follow.arm_hidden
        assert not any(h.visible for h in console.scene.robot.arm_handles)
        target = console.targets.locked.vis_T_palm
        expected = hand_follow_view(console.scene.robot.vis_T_palm, target)
        _wait(
            lambda: np.linalg.norm(client.camera.look_at - expected.look_at) < 0.02,
            what="the camera on the hand and the target",
        )
        # It looks along the approach (the target palm's z), a little down.
        view = np.asarray(client.camera.look_at) - np.asarray(client.camera.position)
        assert float(view @ target[:3, 2]) / np.linalg.norm(view) > 0.8

        # It keeps following (the page's reports of its camera do not end it).
        start = console.robot_updates
        _wait(lambda: console.robot_updates >= start + 40, what="40 robot updates")
        assert console.scene.hand_follow.following and console.scene.hand_follow.arm_hidden

        page.keyboard.press("o")
        operator = console.scene.views["Operator view"]
        _wait(
            lambda: np.linalg.norm(client.camera.position - operator.position) < 0.02,
            what="the operator view",
        )
        _wait(lambda: not console.scene.hand_follow.following, what="the following to end")
        assert not console.scene.hand_follow.arm_hidden
        assert all(h.visible for h in console.scene.robot.arm_handles)
    finally:
        http.delete("/api/lock")
        page.close()


EM_CSS_PX = 12.0  # viser's screen-space label em at font_screen_scale 1, 800 px tall viewport
CHAR_EM = 0.62  # a generous average glyph advance of the system sans-serif, in em
PAD_EM = 0.35  # the label's background margin on each side


def label_rect(client, label, viewport: dict) -> tuple[float, float, float, float] | None:
    """The screen rectangle (x0, y0, x1, y1 px) a scene label covers in `client`'s view, from
    its anchor point projected through the client's camera and its text's size; None if it is
    behind the camera or off screen."""
    from scipy.spatial.transform import Rotation

    w, x, y, z = client.camera.wxyz
    rotation = Rotation.from_quat([x, y, z, w]).as_matrix()
    p = rotation.T @ (np.asarray(label.position) - np.asarray(client.camera.position))
    if p[2] <= 0:
        return None
    focal = (viewport["height"] / 2) / np.tan(client.camera.fov / 2)
    u = viewport["width"] / 2 + focal * p[0] / p[2]
    v = viewport["height"] / 2 + focal * p[1] / p[2]
    if not (0 <= u <= viewport["width"] and 0 <= v <= viewport["height"]):
        return None
    em = EM_CSS_PX * (label.font_screen_scale or 1.0) * viewport["height"] / 800.0
    width = em * (CHAR_EM * len(label.text) + 2 * PAD_EM)
    height = em * (1.2 + 2 * PAD_EM)
    horizontal, vertical = ("center", "center")
    anchor = label.anchor or "center-center"
    if "-" in anchor:
        vertical, horizontal = anchor.split("-")
    x0 = {"left": u, "center": u - width / 2, "right": u - width}[horizontal]
    y0 = {"top": v, "center": v - height / 2, "bottom": v - height}[vertical]
    return (x0, y0, x0 + width, y0 + height)


def _intersect(a, b) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _shown_label_rects(console, panel, client, viewport) -> list[tuple[str, tuple]]:
    labels = [  # the console's own copies of the parts' labels, laid out for its camera
        *panel.part_labels.handles.values(),
        *panel.ghosts.labels,
        *([console.scene.robot.caption] if console.scene.robot.caption else []),
    ]
    rects = [(label.text, label_rect(client, label, viewport)) for label in labels if label.visible]
    return [(text, r) for text, r in rects if r is not None]


def _overlapping(shown: list[tuple[str, tuple]]) -> list[str]:
    return [
        f"{text_a!r} {a} overlaps {text_b!r} {b}"
        for i, (text_a, a) in enumerate(shown)
        for text_b, b in shown[i + 1 :]
        if _intersect(a, b)
    ]


def _assert_apart(
    view: str, console, panel, client, viewport, at_least: int
) -> list[tuple[str, tuple]]:
    """The shown labels' rectangles once the console has laid them out for this view (the
    layout follows the camera's reports, so a view just switched to may show fewer for a
    moment): fails if fewer than `at_least` are shown or two overlap after 10 s."""

    def laid_out() -> bool:
        shown = _shown_label_rects(console, panel, client, viewport)
        return len(shown) >= at_least and not _overlapping(shown)

    try:
        _wait(laid_out, what="the labels laid apart", timeout=10.0)
    except AssertionError:
        pass
    shown = _shown_label_rects(console, panel, client, viewport)
    assert not _overlapping(shown), f"{view}: {_overlapping(shown)}"
    assert len(shown) >= at_least, (view, shown)  # the test sees labels to compare
    return shown


def _show_view(page, console, client, view: str) -> None:
    page.get_by_role("button", name=view, exact=True).click()
    expected = (
        console.scene.views[view].position
        if view != "Hand follow"
        else hand_follow_view(
            console.scene.robot.vis_T_palm, console.targets.locked.vis_T_palm
        ).position
    )
    _wait(
        lambda: np.linalg.norm(client.camera.position - expected) < 0.02,
        what=f"the {view} camera",
    )


def test_no_two_labels_overlap_in_any_view(running_console: RunningConsole, browser) -> None:
    from tests.browser.test_console_browser import open_console

    console, http = running_console.console, running_console.http
    component = next(c for c in http.get("/api/components").json() if c["name"] == "A")
    at = http.get(f"/api/components/{component['id']}/ats").json()[0]
    page, client, panel = open_console(running_console, browser)
    viewport = page.viewport_size
    try:
        # Nothing locked: the parts' labels, apart in every view.
        for view in ("Operator view", "Top", "Side"):
            _show_view(page, console, client, view)
            _assert_apart(view, console, panel, client, viewport, at_least=2)
        # Locked: the parts' labels give way to the target's, which names its part.
        lock = {"at_id": at["id"], "confirm_unreachable": True}
        assert http.put("/api/lock", json=lock).is_success
        _wait(lambda: panel.ghosts.labels, what="the locked ghost's label")
        _wait(
            lambda: not any(label.visible for label in panel.part_labels.handles.values()),
            what="the parts' labels hidden",
        )
        assert not any(label.visible for label in console.scene.appliance_view.labels.values())
        (target_label,) = panel.ghosts.labels
        assert target_label.text.startswith("A · #1 ")
        for view in ("Operator view", "Top", "Side", "Hand follow"):
            _show_view(page, console, client, view)
            shown = _assert_apart(view, console, panel, client, viewport, at_least=1)
            assert target_label.text in [text for text, _ in shown], (view, shown)
        # Unlocked again: the parts' labels are back.
        assert http.delete("/api/lock").is_success
        _wait(
            lambda: all(label.visible for label in console.scene.appliance_view.labels.values()),
            what="the parts' labels back",
        )
        _wait(
            lambda: any(label.visible for label in panel.part_labels.handles.values()),
            what="this console's part labels back",
        )
    finally:
        http.delete("/api/lock")
        page.close()
