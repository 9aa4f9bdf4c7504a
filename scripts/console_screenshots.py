"""Regenerate the console's screenshots in docs/screenshots/: the default view, a locked target
and an upload preview that cuts into the housing, in headless Chromium at 1280x800 (software
WebGL), on a fresh data directory.

    python scripts/console_screenshots.py [--out docs/screenshots]

The console starts with the AT sets it generates for the default cell
(tests/data/default_cell_ats.json), as the browser tests do.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.support.chromium import CHROMIUM, CHROMIUM_ARGS  # noqa: E402
from tests.support.ports import free_port  # noqa: E402
from tests.support.store_samples import seed_default_cell_ats  # noqa: E402

VIEWPORT = {"width": 1280, "height": 800}
SETTLE_MS = 6000  # software WebGL: the first frames take a few seconds


def _start_console(data_dir: Path):
    import uvicorn

    from server.core.settings import Settings
    from server.web.app import create_app

    seed_default_cell_ats(data_dir)  # the ATs the console generates for the default cell
    port = free_port()
    settings = Settings(
        data_dir=data_dir,
        port=port,
        generation_trials=300,
        generation_candidates=12,
        generation_preview_trials=0,
        generation_workers=1,
    )
    app = create_app(settings)
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.05)
    return server, app.state.console, f"http://127.0.0.1:{port}"


def _preview_a_block(url: str) -> None:
    """Preview a 6 cm block placed through the front wall (nothing is stored)."""
    import json

    import httpx
    import trimesh

    fields = {"name": "block", "units": "m", "mass": 0.2, "position": [0.1, -0.19, 0.2]}
    mesh = trimesh.creation.box((0.06, 0.06, 0.06)).export(file_type="stl")
    response = httpx.post(
        f"{url}/api/components/preview",
        data={"fields": json.dumps(fields)},
        files={"mesh": ("block.stl", mesh)},
        timeout=60,
    )
    response.raise_for_status()


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "screenshots")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        server, console, url = _start_console(Path(tmp))
        try:
            console.jobs.wait_idle(timeout=600)
            console.targets.select_component("B")
            with sync_playwright() as playwright:
                browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                page = browser.new_page(viewport=VIEWPORT)
                page.goto(f"{url}/?render=full")  # as on a GPU, not this software renderer
                page.get_by_text("Connected").wait_for(timeout=30_000)
                page.wait_for_timeout(SETTLE_MS)
                page.screenshot(path=str(args.out / "console_default.png"))
                best = console.store.latest_at_set_record(console.targets.component_by_name("B").id)
                # Confirmed even if the default cell's arm cannot reach it (the panel says so).
                console.targets.set_lock(best.at_ids[0], "screenshots", confirm_unreachable=True)
                page.get_by_role("button", name="Focus on the selected part").click()
                page.get_by_text("Locked target:").first.wait_for(timeout=10_000)
                page.wait_for_timeout(SETTLE_MS / 2)
                page.screenshot(path=str(args.out / "console_locked.png"))
                console.targets.set_lock(None, "screenshots")
                _preview_a_block(url)
                page.get_by_role("button", name="Operator view").click()
                page.wait_for_timeout(SETTLE_MS / 2)
                page.screenshot(path=str(args.out / "console_upload_preview.png"))
                browser.close()
        finally:
            server.should_exit = True
    print(f"screenshots in {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
