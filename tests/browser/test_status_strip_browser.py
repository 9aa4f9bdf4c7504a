"""The status strip in a real browser: it follows control, the lock, teleoperation and the
e-stop, and sits in the viewport at 1280x800 and 1024x768 clear of the E-STOP, the enable
button and the safety bar's status line. With a target locked the Teleoperation folder comes
first, its next action in its own colour."""

from __future__ import annotations

import time

import pytest

from tests.browser.conftest import RunningConsole
from tests.browser.test_views_browser import COVERED_POINTS, SAFETY_CONTROLS
from tests.server.conftest import take_control

STRIP = "#atconsole-strip"


def _open(browser, url: str, viewport: dict):
    page = browser.new_page(viewport=viewport)
    page.goto(f"{url}/")
    page.get_by_text("Connected").wait_for(timeout=60_000)
    page.locator(STRIP).filter(has_text="Control: ").wait_for(timeout=60_000)
    return page


def _strip_says(page, *parts: str, timeout_s: float = 30.0) -> str:
    """The strip's text once it contains every one of `parts`."""
    deadline = time.monotonic() + timeout_s
    while True:
        text = page.locator(STRIP).inner_text()
        if all(part in text for part in parts):
            return text
        assert time.monotonic() < deadline, f"the strip says {text!r}, not {parts}"
        time.sleep(0.1)


def _apart(a: dict, b: dict) -> bool:
    return (
        a["x"] + a["width"] <= b["x"]
        or b["x"] + b["width"] <= a["x"]
        or a["y"] + a["height"] <= b["y"]
        or b["y"] + b["height"] <= a["y"]
    )


def _assert_placed(page, size: tuple[int, int]) -> None:
    strip = page.locator(STRIP).bounding_box()
    assert strip is not None and strip["width"] > 0 and strip["height"] > 0
    assert strip["x"] >= 0 and strip["y"] >= 0
    assert strip["x"] + strip["width"] <= size[0] and strip["y"] + strip["height"] <= size[1]
    for selector in SAFETY_CONTROLS:
        box = page.locator(selector).bounding_box()
        if box is not None:  # the status line is not laid out while it is empty
            assert _apart(strip, box), (selector, strip, box)
        assert page.evaluate(COVERED_POINTS, selector) == [], selector


def _folder_y(page, label: str) -> float:
    return page.get_by_text(label, exact=True).first.bounding_box()["y"]


def _wait_teleop_above_component(page, above: bool) -> None:
    deadline = time.monotonic() + 10.0
    while (_folder_y(page, "Teleoperation") < _folder_y(page, "Component")) != above:
        assert time.monotonic() < deadline, f"the Teleoperation folder not {above=}"
        time.sleep(0.1)


def _backgrounds(page, *buttons: str) -> list[str]:
    """The buttons' background colours, the pointer away from them (not hovered)."""
    page.mouse.move(400, 700)
    page.wait_for_timeout(300)  # past the hover's transition
    return [
        page.get_by_role("button", name=b, exact=True).evaluate(
            "b => getComputedStyle(b).backgroundColor"
        )
        for b in buttons
    ]


def _wait_primary(page, primary: str, other: str) -> None:
    """`primary` in its own colour, `other` in that of Stop (never the primary here)."""
    deadline = time.monotonic() + 10.0
    while True:
        mine, theirs, stop = _backgrounds(page, primary, other, "Stop teleoperation")
        if mine != stop and theirs == stop:
            return
        assert time.monotonic() < deadline, (primary, mine, other, theirs, stop)


def _wait_no_holder(running_console: RunningConsole) -> None:
    deadline = time.monotonic() + 5.0  # an earlier test's console may still be going away
    while running_console.http.get("/api/control").json()["holder"] is not None:
        assert time.monotonic() < deadline, "control still held before the test"
        time.sleep(0.1)


@pytest.mark.parametrize("size", [(1280, 800), (1024, 768)])
def test_the_strip_is_in_view_and_clear_of_the_safety_controls(
    running_console: RunningConsole, browser, size: tuple[int, int]
) -> None:
    page = _open(browser, running_console.url, {"width": size[0], "height": size[1]})
    try:
        _assert_placed(page, size)
        # A message on the bar (a refused enable, wrapped) moves the strip down with it.
        page.evaluate(
            "document.getElementById('atconsole-safety-msg').textContent = "
            "'enabling motion refused: take control first. '.repeat(4)"
        )
        page.wait_for_timeout(500)
        _assert_placed(page, size)
    finally:
        page.close()


def test_the_strip_follows_control_lock_teleop_and_estop(
    running_console: RunningConsole, browser
) -> None:
    http = running_console.http
    _wait_no_holder(running_console)
    http.delete("/api/lock")
    page = _open(browser, running_console.url, {"width": 1280, "height": 800})
    try:
        _strip_says(page, "Control: nobody", "Latch: released", "Teleop: stopped")
        _strip_says(page, "Target: none", "Loop: —")
        _wait_teleop_above_component(page, False)  # nothing to teleoperate onto yet

        component = next(c for c in http.get("/api/components").json() if c["name"] == "A")
        at = http.get(f"/api/components/{component['id']}/ats").json()[0]
        lock = {"at_id": at["id"], "confirm_unreachable": True}
        assert http.put("/api/lock", json=lock).is_success
        _strip_says(page, "Target: A #1")
        _wait_teleop_above_component(page, True)  # a target: the controls come first
        _wait_primary(page, "Take control", "Start teleoperation")

        # A refusal's notification shows below the strip, not under it.
        page.get_by_role("button", name="Start teleoperation").click()
        notice = page.locator(".mantine-Notification-root").filter(has_text="take control")
        notice.wait_for(timeout=10_000)
        strip = page.locator(STRIP).bounding_box()
        assert notice.bounding_box()["y"] >= strip["y"] + strip["height"]

        page.get_by_role("button", name="Take control").click()
        name = http.get("/api/control").json()["holder"]["name"]
        _strip_says(page, f"Control: {name} (you)")
        _wait_primary(page, "Start teleoperation", "Take control")

        page.get_by_role("button", name="Start teleoperation").click()
        text = _strip_says(page, "Teleop: running — holding: enable released", "Loop: hand ")
        assert "Loop: —" not in text

        page.get_by_role("button", name="E-STOP", exact=True).click()
        _strip_says(page, "Latch: E-STOP", "holding: latched")
        assert page.locator(f"{STRIP}[data-alert=true]").count() == 1
    finally:
        page.close()
        http.post("/api/teleop/stop")
        _wait_no_holder(running_console)  # the page's console let go of control on closing
        holder = take_control(http, "test")
        assert http.post("/api/teleop/rearm", headers=holder).status_code == 200
        http.delete("/api/control", headers=holder)
        http.delete("/api/lock")
