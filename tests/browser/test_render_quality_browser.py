"""The viewer's render quality in a real browser: on a software renderer (this Chromium's
SwiftShader) viser's WebGL context is created without multisample antialiasing and the canvas
at 0.75 of the display's pixel ratio; `?render=full` on the console's URL restores viser's
defaults."""

from __future__ import annotations

from tests.browser.conftest import RunningConsole
from tests.support.chromium import VIEWPORT

# The viewer's own canvas: the largest one with a WebGL2 context (viser also has a 2D overlay).
_VIEWER_CANVAS = """() => {
  const canvases = Array.from(document.querySelectorAll('canvas'))
    .filter((c) => c.width * c.height > 0)
    .sort((a, b) => b.width * b.height - a.width * a.height);
  for (const canvas of canvases) {
    const gl = canvas.getContext('webgl2');
    if (gl !== null) {
      return {...gl.getContextAttributes(), width: canvas.width, cssWidth: canvas.clientWidth};
    }
  }
  return null;
}"""


def _viewer(browser, url: str) -> tuple[dict, dict, str]:
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(url)
        page.get_by_text("Connected").wait_for(timeout=30_000)
        page.wait_for_function(f"({_VIEWER_CANVAS})() !== null", timeout=30_000)
        page.wait_for_timeout(1000)  # the canvas has its size
        marks = page.evaluate("() => ({...document.documentElement.dataset})")
        return marks, page.evaluate(_VIEWER_CANVAS), page.url
    finally:
        page.close()


def test_software_renderer_draws_fast(running_console: RunningConsole, browser) -> None:
    marks, canvas, url = _viewer(browser, f"{running_console.url}/")
    assert "SwiftShader" in marks["atconsoleRenderer"], marks
    assert marks["atconsoleRender"] == "fast"
    assert canvas["antialias"] is False
    assert canvas["preserveDrawingBuffer"] is True  # what else viser asked for is kept
    assert "fixedDpr=0.75" in url
    assert abs(canvas["width"] - 0.75 * canvas["cssWidth"]) <= 1, canvas


def test_render_full_in_the_url_overrides(running_console: RunningConsole, browser) -> None:
    marks, canvas, url = _viewer(browser, f"{running_console.url}/?render=full")
    assert marks["atconsoleRender"] == "full"
    assert canvas["antialias"] is True
    assert "fixedDpr" not in url
