"""The pinned safety bar in a real browser: E-STOP in the first screen at 1280x800 without
scrolling, and the hold-to-run enable: held while pressed, released on pointer-up and on blur."""

from __future__ import annotations

import re
import time

from tests.browser.conftest import RunningConsole
from tests.server.conftest import take_control

FIRST_SCREEN = {"width": 1280, "height": 800}


def _open(browser, url: str):
    page = browser.new_page(viewport=FIRST_SCREEN)
    page.goto(f"{url}/")
    page.get_by_text("Connected").wait_for(timeout=30_000)
    page.locator("[data-atconsole-client]").wait_for(state="attached", timeout=30_000)
    return page


def _deadman(running_console: RunningConsole) -> bool:
    return bool(running_console.http.get("/api/teleop").json()["deadman"])


def _wait_deadman(running_console: RunningConsole, held: bool, within_s: float) -> float:
    """Seconds until the API shows the deadman `held`; fails after `within_s`."""
    started = time.monotonic()
    while _deadman(running_console) != held:
        assert time.monotonic() - started < within_s, f"deadman did not become {held}"
        time.sleep(0.03)
    return time.monotonic() - started


def _press_and_hold(page) -> None:
    box = page.locator("#atconsole-enable").bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()


def test_estop_is_in_the_first_screen_on_top_and_latches(
    running_console: RunningConsole, browser
) -> None:
    http = running_console.http
    page = _open(browser, running_console.url)
    try:
        page.wait_for_timeout(3000)  # the panel and scene have laid out
        assert page.evaluate("window.scrollY") == 0
        box = page.locator("#atconsole-estop").bounding_box()
        assert box is not None and box["width"] >= 80 and box["height"] >= 40
        assert box["x"] >= 0 and box["y"] >= 0
        assert box["x"] + box["width"] <= FIRST_SCREEN["width"]
        assert box["y"] + box["height"] <= FIRST_SCREEN["height"]
        # Nothing (the viser panel, a notification) covers its centre.
        on_top = page.evaluate(
            "([x, y]) => document.elementFromPoint(x, y)?.id",
            [box["x"] + box["width"] / 2, box["y"] + box["height"] / 2],
        )
        assert on_top == "atconsole-estop"
        page.get_by_role("button", name="E-STOP", exact=True).click()
        # "pressed" until the bar's next look at the stored latch says "latched".
        confirmed = re.compile(r"E-STOP (pressed|latched): re-arm")
        page.locator("#atconsole-safety-msg").filter(has_text=confirmed).wait_for(timeout=10_000)
        latch = http.get("/api/control/latch").json()
        assert latch["estop"] and latch["estop_by"].startswith("console-")
    finally:
        holder = take_control(http, "test")
        assert http.post("/api/teleop/rearm", headers=holder).status_code == 200
        http.delete("/api/control", headers=holder)
        page.close()


def test_enable_is_held_only_while_pressed_and_released_on_pointer_up_and_blur(
    running_console: RunningConsole, browser
) -> None:
    http = running_console.http
    page = _open(browser, running_console.url)
    try:
        page.get_by_role("button", name="Take control").click()
        page.get_by_text("Control: you.").wait_for(timeout=30_000)
        page.get_by_role("button", name="Start teleoperation").click()
        page.get_by_text("Holding (deadman).").wait_for(timeout=30_000)
        assert not _deadman(running_console)

        _press_and_hold(page)
        _wait_deadman(running_console, True, within_s=2.0)
        page.locator("#atconsole-enable[data-state=held]").wait_for(timeout=5000)
        page.wait_for_timeout(2500)  # over two leases long: the held button keeps renewing it
        assert _deadman(running_console)
        page.get_by_text("Following the operator.").wait_for(timeout=30_000)
        page.mouse.up()
        assert _wait_deadman(running_console, False, within_s=1.0) < 1.0
        page.locator("#atconsole-enable[data-state=released]").wait_for(timeout=5000)

        _press_and_hold(page)
        _wait_deadman(running_console, True, within_s=2.0)
        page.evaluate("window.dispatchEvent(new FocusEvent('blur'))")  # the window loses focus
        _wait_deadman(running_console, False, within_s=1.0)
        page.locator("#atconsole-safety-msg").filter(has_text="lost focus").wait_for(timeout=5000)
        page.wait_for_timeout(1300)  # past a lease: the still-pressed button does not renew it
        assert not _deadman(running_console)
        page.mouse.up()
    finally:
        http.post("/api/teleop/stop")
        page.close()


def test_enable_refused_without_control_says_why(running_console: RunningConsole, browser) -> None:
    deadline = time.monotonic() + 5.0  # an earlier test's console may still be going away
    while running_console.http.get("/api/control").json()["holder"] is not None:
        assert time.monotonic() < deadline, "control still held before the test"
        time.sleep(0.1)
    page = _open(browser, running_console.url)
    try:
        _press_and_hold(page)
        message = page.locator("#atconsole-safety-msg")
        message.filter(has_text="enabling motion refused: take control first").wait_for(
            timeout=10_000
        )
        page.locator("#atconsole-enable[data-state=refused]").wait_for(timeout=5000)
        assert not _deadman(running_console)
        page.mouse.up()
    finally:
        page.close()
