"""Hold-to-run in a real browser: every way a hold can end releases it, with zero arm and hand
commands after the release, and the button says "enabled" only while the console does."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator

import pytest

from tests.browser.conftest import RunningConsole
from tests.browser.test_safety_bar_browser import _open

CHECKBOX = "Clutch: follow the wrist"
ENABLE = "#atconsole-enable"
QUIET_CYCLES = 40  # loop cycles (~0.4 s at 100 Hz) watched for commands after a release


def _status(running_console: RunningConsole) -> dict:
    return running_console.http.get("/api/teleop").json()


def _until(condition: Callable[[], bool], within_s: float, what: str) -> float:
    started = time.monotonic()
    while not condition():
        assert time.monotonic() - started < within_s, f"timed out ({within_s} s): {what}"
        time.sleep(0.03)
    return time.monotonic() - started


def _commands(status: dict) -> tuple[int, int]:
    return status.get("arm_commands", 0), status.get("hand_commands", 0)


@pytest.fixture
def in_control(running_console: RunningConsole, browser) -> Iterator:
    """A page in control of a running teleoperation, nothing held."""
    http = running_console.http
    _until(lambda: http.get("/api/control").json()["holder"] is None, 5.0, "control free")
    page = _open(browser, running_console.url)
    try:
        page.get_by_role("button", name="Take control").click()
        page.get_by_text("Control: you.").wait_for(timeout=30_000)
        page.get_by_role("button", name="Start teleoperation").click()
        page.get_by_text("Holding (deadman).").wait_for(timeout=30_000)
        yield page
    finally:
        http.post("/api/teleop/stop")
        page.close()


def _hold_space(page) -> None:
    page.locator(ENABLE).focus()
    page.keyboard.down("Space")


def _hold_pointer(page) -> None:
    box = page.locator(ENABLE).bounding_box()
    page.mouse.move(box["x"] + box["width"] / 2, box["y"] + box["height"] / 2)
    page.mouse.down()


def _enabled(running_console: RunningConsole, page) -> None:
    """Wait for motion enabled as the console says, and commands flowing, and the button held."""
    try:
        _until(lambda: _status(running_console)["motion_enabled"], 5.0, "motion enabled")
    except AssertionError as e:
        bar = page.locator("#atconsole-safety").inner_text()
        state = page.locator(ENABLE).get_attribute("data-state")
        raise AssertionError(f"{e}; the bar says {bar!r} ({state})") from None
    try:
        page.locator(f"{ENABLE}[data-state=held]").wait_for(timeout=10_000)
    except Exception as e:  # say what ended the hold
        why = page.locator(ENABLE).get_attribute("data-released-by")
        raise AssertionError(f"the button was not shown held (released by: {why})") from e
    before = _commands(_status(running_console))
    _until(lambda: _commands(_status(running_console)) > before, 10.0, "commands while held")


def _released_and_quiet(running_console: RunningConsole, page) -> None:
    """The deadman released (within a lease), the loop holding, and then zero commands."""
    _until(lambda: not _status(running_console)["deadman"], 1.5, "deadman released")
    _until(lambda: not _status(running_console).get("moving"), 2.0, "the loop to hold")
    status = _status(running_console)
    commands, cycles = _commands(status), status["cycles"]
    _until(lambda: _status(running_console)["cycles"] >= cycles + QUIET_CYCLES, 10.0, "cycles")
    assert _commands(_status(running_console)) == commands, "commands after the release"
    # The button follows within a renewal's answer (or the latch's next look).
    _until(lambda: page.locator(ENABLE).get_attribute("data-state") != "held", 3.0, "not held")


def test_space_held_then_a_checkbox_clicked_then_space_released(
    running_console: RunningConsole, in_control
) -> None:
    page = in_control
    _hold_space(page)
    _enabled(running_console, page)
    page.get_by_label(CHECKBOX).click()  # the focus (and the later key-up) go elsewhere
    page.keyboard.up("Space")
    _released_and_quiet(running_console, page)
    assert "Enable released" in page.locator("#atconsole-safety-msg").inner_text()


ENDINGS: dict[str, Callable] = {
    # key up on another element than the button (the focus stays on the button)
    "key up anywhere": lambda page: page.evaluate(
        "document.body.dispatchEvent(new KeyboardEvent('keyup', {key: ' ', bubbles: true}))"
    ),
    "focus moves to another control": lambda page: page.get_by_label(CHECKBOX).focus(),
    "window blur": lambda page: page.evaluate("window.dispatchEvent(new FocusEvent('blur'))"),
    "tab hidden": lambda page: page.evaluate(
        "Object.defineProperty(document, 'visibilityState', {value: 'hidden', configurable: true});"
        "document.dispatchEvent(new Event('visibilitychange'));"
        "setTimeout(() => { delete document.visibilityState; }, 0);"
    ),
    "page hide": lambda page: page.evaluate("window.dispatchEvent(new Event('pagehide'))"),
}


@pytest.mark.parametrize("ending", list(ENDINGS))
def test_a_space_hold_ends_on(running_console: RunningConsole, in_control, ending: str) -> None:
    page = in_control
    _hold_space(page)
    _enabled(running_console, page)
    ENDINGS[ending](page)
    _released_and_quiet(running_console, page)
    page.keyboard.up("Space")


def test_a_pointer_hold_ends_on_pointer_up_or_cancel_anywhere(
    running_console: RunningConsole, in_control
) -> None:
    page = in_control
    _hold_pointer(page)
    _enabled(running_console, page)
    page.mouse.move(600, 500)  # off the button, then up
    page.mouse.up()
    _released_and_quiet(running_console, page)
    _hold_pointer(page)
    _enabled(running_console, page)
    page.evaluate("document.body.dispatchEvent(new PointerEvent('pointercancel', {bubbles: true}))")
    _released_and_quiet(running_console, page)
    page.mouse.up()


def test_a_hold_ends_when_the_connection_is_lost(
    running_console: RunningConsole, in_control
) -> None:
    page = in_control
    _hold_pointer(page)
    _enabled(running_console, page)
    page.context.set_offline(True)
    try:
        _released_and_quiet(running_console, page)
        page.locator(f"{ENABLE}[data-state=released]").wait_for(timeout=5000)
    finally:
        page.context.set_offline(False)
        page.mouse.up()


def test_a_hold_ends_with_the_lease_when_renewals_stop_arriving(
    running_console: RunningConsole, in_control
) -> None:
    page = in_control
    _hold_pointer(page)
    _enabled(running_console, page)
    page.route("**/api/teleop/deadman", lambda route: None)  # held requests never arrive
    try:
        _released_and_quiet(running_console, page)  # the console's lease let go
        page.locator("#atconsole-safety-msg").filter(has_text="did not answer").wait_for(
            timeout=5000
        )
        assert page.locator(ENABLE).get_attribute("data-state") != "held"
    finally:
        page.unroute("**/api/teleop/deadman")
        page.mouse.up()


def test_latched_the_button_says_so_and_the_line_clears_on_rearm(
    running_console: RunningConsole, in_control
) -> None:
    page, http = in_control, running_console.http
    _hold_pointer(page)
    _enabled(running_console, page)
    assert http.post("/api/teleop/estop").status_code == 200  # another console's e-stop
    _released_and_quiet(running_console, page)
    page.locator(f"{ENABLE}[data-state=latched]").wait_for(timeout=5000)
    page.mouse.up()
    # Held again while latched: refused, never shown enabled, nothing moves.
    _hold_pointer(page)
    page.locator("#atconsole-safety-msg").filter(has_text="latched").wait_for(timeout=5000)
    for _ in range(10):
        assert page.locator(ENABLE).get_attribute("data-state") == "latched"
        assert not _status(running_console)["motion_enabled"]
        page.wait_for_timeout(100)
    assert "Latched" in page.locator(ENABLE).inner_text()
    page.mouse.up()
    page.get_by_role("button", name="Re-arm e-stop").click()
    _until(lambda: not http.get("/api/control/latch").json()["engaged"], 10.0, "re-armed")
    page.locator("#atconsole-safety-msg").filter(has_text="latched").wait_for(
        state="detached", timeout=5000
    )
    assert "E-STOP" not in page.locator("#atconsole-safety-msg").inner_text()
    page.locator(f"{ENABLE}[data-state=released]").wait_for(timeout=5000)
