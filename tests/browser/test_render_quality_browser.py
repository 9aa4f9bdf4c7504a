"""The viewer's render quality in a real browser: on a software renderer (this Chromium's
SwiftShader) viser's WebGL context is created without multisample antialiasing, and
`?antialias=on` on the console's URL brings it back."""

from __future__ import annotations

from tests.browser.conftest import VIEWPORT, RunningConsole

# The viewer's own canvas: the largest one with a WebGL2 context (viser also has a 2D overlay).
_VIEWER_CONTEXT = """() => {
  const canvases = Array.from(document.querySelectorAll('canvas'))
    .filter((c) => c.width * c.height > 0)
    .sort((a, b) => b.width * b.height - a.width * a.height);
  for (const canvas of canvases) {
    const gl = canvas.getContext('webgl2');
    if (gl !== null) return gl.getContextAttributes();
  }
  return null;
}"""


def _viewer_attributes(browser, url: str) -> tuple[dict, dict]:
    page = browser.new_page(viewport=VIEWPORT)
    try:
        page.goto(url)
        page.get_by_text("Connected").wait_for(timeout=30_000)
        page.wait_for_function(f"({_VIEWER_CONTEXT})() !== null", timeout=30_000)
        marks = page.evaluate("() => ({...document.documentElement.dataset})")
        return marks, page.evaluate(_VIEWER_CONTEXT)
    finally:
        page.close()


def test_software_renderer_draws_without_antialiasing(
    running_console: RunningConsole, browser
) -> None:
    marks, attributes = _viewer_attributes(browser, f"{running_console.url}/")
    assert "SwiftShader" in marks["atconsoleRenderer"], marks
    assert marks["atconsoleAntialias"] == "off"
    assert attributes["antialias"] is False
    # Everything else viser asked for is kept.
    assert attributes["preserveDrawingBuffer"] is True


def test_antialias_on_in_the_url_overrides(running_console: RunningConsole, browser) -> None:
    marks, attributes = _viewer_attributes(browser, f"{running_console.url}/?antialias=on")
    assert marks["atconsoleAntialias"] == "on"
    assert attributes["antialias"] is True
