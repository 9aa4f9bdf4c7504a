"""Control ownership in real browsers: two consoles, one in control; the other cannot enable
motion but can press the e-stop; closing the holder's page frees control within 2 s."""

from __future__ import annotations

import time

from tests.browser.conftest import RunningConsole
from tests.browser.test_console_browser import _open_console


def _api_status(running_console: RunningConsole) -> dict:
    return running_console.http.get("/api/teleop").json()


def test_the_second_console_cannot_enable_and_both_can_estop(
    running_console: RunningConsole, browser
) -> None:
    http = running_console.http
    first = _open_console(browser, running_console.url)
    second = _open_console(browser, running_console.url)
    try:
        first.get_by_role("button", name="Take control").click()
        first.get_by_text("Control: you.").wait_for(timeout=30_000)
        holder = http.get("/api/control").json()["holder"]["name"]
        second.get_by_text(f"Control: {holder}.").wait_for(timeout=30_000)  # seen by the other
        first.get_by_role("button", name="Start teleoperation").click()
        first.get_by_text("Holding (deadman).").wait_for(timeout=30_000)

        second.locator("#atconsole-enable").hover()
        second.mouse.down()  # refused: not in control
        second.locator("#atconsole-safety-msg").filter(has_text="holds control").wait_for(
            timeout=10_000
        )
        assert not _api_status(running_console)["deadman"]
        second.mouse.up()
        second.get_by_role("button", name="Take control").click()
        assert http.get("/api/control").json()["holder"]["name"] == holder

        first.locator("#atconsole-enable").hover()
        first.mouse.down()
        first.get_by_text("Following the operator.").wait_for(timeout=30_000)
        second.get_by_role("button", name="E-STOP", exact=True).click()  # anyone may
        first.locator("#atconsole-safety-msg").filter(has_text="E-STOP latched").wait_for(
            timeout=30_000
        )
        status = _api_status(running_console)
        assert status["estop_latched"] and status["latch"]["estop_by"].startswith("console-")
        # The holder still presses enable: the loop holds on the latch, and re-arming waits
        # for the enable to be let go.
        first.mouse.up()
        deadline = time.monotonic() + 2.0
        while _api_status(running_console)["deadman"]:
            assert time.monotonic() < deadline, "enable not released on pointer-up"
            time.sleep(0.05)
        first.get_by_role("button", name="Re-arm e-stop").click()
        first.get_by_text("Holding (deadman).").wait_for(timeout=30_000)
        first.get_by_role("button", name="E-STOP", exact=True).click()  # the holder too
        second.locator("#atconsole-safety-msg").filter(has_text="E-STOP latched").wait_for(
            timeout=30_000
        )
        first.get_by_role("button", name="Re-arm e-stop").click()
        first.get_by_text("Holding (deadman).").wait_for(timeout=30_000)

        first.close()  # the holder's browser goes away: control lapses within 2 s
        closed_at = time.monotonic()
        while http.get("/api/control").json()["holder"] is not None:
            assert time.monotonic() - closed_at < 2.0, "control did not lapse within 2 s"
            time.sleep(0.05)
        second.get_by_text("Control: nobody.").wait_for(timeout=30_000)
    finally:
        http.post("/api/teleop/stop")
        for page in (first, second):
            if not page.is_closed():
                page.close()
