"""Console speed: upload accepted -> first AT visible and -> job done (a shipped component's mesh),
scene update time for 200 ghosts, and click-to-lock latency in headless Chromium, with the live
robot moving (the embedded default's idle demo) and still.

    python benchmarks/bench_console.py [--clicks 10] [--clicks-only] [--json PATH]

Runs a real console (uvicorn in this process, fresh data dir, default generation settings) and
Debian's Chromium through Playwright (software WebGL). `--clicks-only` starts it on the default
cell's AT sets of tests/data instead (no generation, no upload) and times only the clicks.
Click-to-lock is timed twice: from Playwright's click to its locator seeing "Locked target:"
(it polls, so this reads late by up to its polling step) and inside the page, from the
pointerdown event to the frame after a MutationObserver saw the text (the operator's view).
The server's share (the click message handled, the lock drawn) and the page's frame intervals
before the clicks (requestAnimationFrame, 60 frames) are reported too. Prints
medians; no verdicts.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from operator_ui.ghost_controls import DEFAULT_TOP_N  # noqa: E402
from tests.support.chromium import CHROMIUM, CHROMIUM_ARGS, VIEWPORT  # noqa: E402
from tests.support.ports import free_port  # noqa: E402
from tests.support.scene_projection import palm_center, project  # noqa: E402


def _start_console(data_dir: Path):
    import uvicorn

    from server.core.settings import Settings
    from server.web.app import create_app

    port = free_port()
    app = create_app(Settings(data_dir=data_dir, port=port))
    server = uvicorn.Server(uvicorn.Config(app, host="127.0.0.1", port=port, log_level="warning"))
    threading.Thread(target=server.run, daemon=True).start()
    while not server.started:
        time.sleep(0.05)
    return server, app.state.console, f"http://127.0.0.1:{port}"


def _upload_timing(console, url: str) -> dict[str, float]:
    import httpx

    from assets import asset_path
    from sim import appliance

    shipped = appliance.load(asset_path("appliances", "microwave", "microwave.yaml")).component("A")
    events: dict[str, float] = {}
    original = console._on_job_event

    def timed(event) -> None:
        if event.get("type") in ("preview", "ats"):
            original(event)  # shown in the scene when this returns
            events.setdefault(event["type"], time.perf_counter())
            return
        original(event)

    console._on_job_event = timed
    console.jobs._on_event = timed
    fields = {
        "name": "A",  # a new version of shipped A: replaces it
        "units": "m",
        "mass": shipped.mass,
        "com": shipped.com_object.tolist(),
        "position": shipped.appliance_T_object[:3, 3].tolist(),
        "rpy_deg": [0, 0, 0],
        "extraction_direction": shipped.extraction_direction.tolist(),
    }
    with httpx.Client(base_url=url, timeout=60) as http:
        response = http.post(
            "/api/components",
            data={"fields": json.dumps(fields)},
            files={"mesh": ("upload.bin", shipped.mesh_path.read_bytes())},
        )
        accepted = time.perf_counter()
        response.raise_for_status()
        job_id = response.json()["job_id"]
        while http.get(f"/api/jobs/{job_id}").json()["status"] not in ("done", "failed"):
            time.sleep(0.05)
        done = time.perf_counter()
    first = min(events.values()) if events else float("nan")
    return {
        "upload_to_first_at_visible_s": first - accepted,
        "upload_to_job_done_s": done - accepted,
    }


def _most_ats(console) -> str:
    """The shipped component with the most ATs (the one the clicks and redraws use)."""
    sizes = {}
    for name in ("A", "B", "C"):
        record = console.store.latest_at_set_record(console.targets.component_by_name(name).id)
        sizes[name] = len(record.at_set.templates) if record is not None else 0
    return max(sizes, key=sizes.__getitem__)


def _ghost_update_timing(console, name: str, repeats: int = 15) -> dict[str, float]:
    from sim.transforms import se3

    record = console.store.latest_at_set_record(console.targets.component_by_name(name).id)
    base = record.at_set
    rng = np.random.default_rng(0)
    templates = []
    for i in range(200):
        t = base.templates[i % len(base.templates)]
        jitter = se3(None, rng.normal(0, 0.002, 3))
        templates.append(
            dataclasses.replace(
                t, id=f"{name}-bench{i:03d}", object_T_palm=t.object_T_palm @ jitter
            )
        )
    at_set = dataclasses.replace(base, templates=tuple(templates))
    panel = console.scene.open_panel(console.viser)  # a console-less panel: every page sees it
    try:
        panel.controls.top_n_slider.value = panel.controls.top_n_slider.max  # every ghost drawn
        vis_T_object = console.scene.vis_T_object(name)
        times = []
        for _ in range(repeats):
            started = time.perf_counter()
            panel.show_ats(name, vis_T_object, at_set)
            times.append(time.perf_counter() - started)
    finally:
        console.scene.close_panel(panel)
    return {"scene_update_200_ghosts_ms": 1000 * statistics.median(times)}


# Installed before each timed click: the pointerdown's time and the first animation frame after
# the text appeared (performance.now(), ms).
_WATCH_LOCK = """() => {
  window.__pressedAt = null; window.__lockShownAt = null;
  document.addEventListener('pointerdown', (e) => { window.__pressedAt = e.timeStamp; },
                            {once: true, capture: true});
  const observer = new MutationObserver(() => {
    if (window.__lockSeen || !document.body.textContent.includes('Locked target:')) return;
    window.__lockSeen = true; observer.disconnect();
    requestAnimationFrame(() => { window.__lockShownAt = performance.now(); });
  });
  window.__lockSeen = false;
  observer.observe(document.body, {subtree: true, childList: true, characterData: true});
}"""


# How often the page shows a new alignment readout (per s over `ms`): the gauges' HTML is read
# at every animation frame, each change counted.
_GAUGE_CHANGES = """async (ms) => {
  const read = () => { const g = document.querySelector('.atconsole-gauges');
                       return g ? g.outerHTML : null; };
  let changes = 0, last = read(); const start = performance.now();
  return await new Promise((done) => {
    const frame = () => { const now = read();
      if (now !== null && now !== last) { changes += 1; last = now; }
      if (performance.now() - start < ms) requestAnimationFrame(frame);
      else done(1000 * changes / ms); };
    requestAnimationFrame(frame);
  });
}"""
GAUGE_WINDOW_S = 5.0


def _gauge_rate(console, page) -> dict[str, float]:
    """With the target locked: the robot updates per s (each one recomputes the gauges), the
    gauges resent per s (those that changed what they show) and the changes the page showed."""
    updates, sent = console.robot_updates, console.scene.gauges.sent
    in_page = page.evaluate(_GAUGE_CHANGES, 1000 * GAUGE_WINDOW_S)
    return {
        "gauge_robot_updates_per_s": (console.robot_updates - updates) / GAUGE_WINDOW_S,
        "gauge_resent_per_s": (console.scene.gauges.sent - sent) / GAUGE_WINDOW_S,
        "gauge_changes_in_page_per_s": float(in_page),
    }


# 60 requestAnimationFrame intervals (ms): how long the page's frames take (viser renders on
# demand: 16.7 ms is an idle frame at the display rate, longer ones are renders).
_FRAME_INTERVALS = """async () => {
  const intervals = []; let last = performance.now();
  await new Promise((done) => {
    const frame = (t) => { intervals.push(t - last); last = t;
      if (intervals.length < 60) requestAnimationFrame(frame); else done(); };
    requestAnimationFrame(frame);
  });
  return intervals;
}"""


def _server_clock(console) -> list[float]:
    """Wrap the console's ghost-click handler (once): the seconds it took per click, appended
    to the list returned (the same list on every call)."""
    if hasattr(console.targets, "bench_handled"):
        return console.targets.bench_handled
    handled: list[float] = []
    console.targets.bench_handled = handled
    original = console.targets.console_clicked

    def timed(panel, at_key) -> None:
        started = time.perf_counter()
        original(panel, at_key)
        handled.append(time.perf_counter() - started)

    console.targets.console_clicked = timed
    return handled


def _click_timing(console, url: str, name: str, clicks: int, top_n: int) -> dict[str, float]:
    """Clicks on the best ghost of `name` with `top_n` drawn (a lock then draws it alone)."""
    from playwright.sync_api import sync_playwright

    console.targets.select_component(name)
    latencies, in_page, server_s = [], [], []
    with sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        page = browser.new_page(viewport=VIEWPORT)
        page.goto(f"{url}/")
        page.get_by_text("Connected").wait_for(timeout=30_000)
        page.wait_for_timeout(6000)
        client = next(iter(console.viser.get_clients().values()))
        panel = console.scene.panel(client.client_id)  # the page's own Ghosts panel
        panel.controls.top_n_slider.value = top_n
        key = panel.ghosts.shown_ids[0]
        center = palm_center(console, panel, key)
        client.camera.position = tuple(center + np.array([-0.2, -0.2, 0.35]))
        client.camera.look_at = tuple(center)
        page.wait_for_timeout(2500)
        x, y = project(client, center)
        frames = page.evaluate(_FRAME_INTERVALS)
        for _ in range(clicks):
            console.targets.set_lock(None, "bench")
            page.get_by_text("No target locked.").wait_for(timeout=30_000)
            # The unlocked ghosts are drawn again after the text: let the page draw them before
            # the click (not timed), or the click can land on nothing.
            page.wait_for_timeout(1500)
            if key in panel.ghosts.unreachable:  # the first click asks to confirm
                page.mouse.click(x, y)
                page.get_by_text(f"{key} is not reachable").wait_for(timeout=10_000)
            page.evaluate(_WATCH_LOCK)
            handled = _server_clock(console)
            handled.clear()
            started = time.perf_counter()
            page.mouse.click(x, y)
            # With more than one drawn another ghost may be in front: any lock counts.
            page.get_by_text("Locked target:").wait_for(timeout=10_000)
            latencies.append(time.perf_counter() - started)
            page.wait_for_function("() => window.__lockShownAt !== null", timeout=10_000)
            in_page.append(page.evaluate("() => window.__lockShownAt - window.__pressedAt"))
            server_s.extend(handled)
        gauges = _gauge_rate(console, page)  # the last click's lock is still on
        browser.close()
    ms = sorted(1000 * v for v in latencies)
    page_ms = sorted(in_page)
    server_ms = sorted(1000 * v for v in server_s)
    figures = {
        "click_to_lock_p50_ms": statistics.median(ms),
        "click_to_lock_p90_ms": float(np.percentile(ms, 90)),
        "click_to_lock_max_ms": ms[-1],
        "in_page_press_to_lock_p50_ms": statistics.median(page_ms),
        "in_page_press_to_lock_p90_ms": float(np.percentile(page_ms, 90)),
        "in_page_press_to_lock_max_ms": page_ms[-1],
        "server_click_handled_p50_ms": statistics.median(server_ms) if server_ms else -1.0,
        "server_click_handled_p90_ms": (float(np.percentile(server_ms, 90)) if server_ms else -1.0),
        "frame_interval_p50_ms": statistics.median(frames),
        "frame_interval_p90_ms": float(np.percentile(frames, 90)),
        "clicks": len(ms),
        **gauges,
    }
    print(f"clicks on {name}, top {top_n}: {figures}", flush=True)
    return figures


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--clicks", type=int, default=10)
    parser.add_argument("--clicks-only", action="store_true", help="seeded ATs, clicks only")
    parser.add_argument("--json", default=None)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.clicks_only:
            from sim import at_file
            from tests.support.store_samples import DEFAULT_CELL_ATS, seed_store

            seed_store(Path(tmp), at_file.load(DEFAULT_CELL_ATS))
        server, console, url = _start_console(Path(tmp))
        try:
            started = time.perf_counter()
            console.jobs.wait_idle(timeout=600)
            figures: dict[str, float] = {}
            if not args.clicks_only:
                figures["initial_generation_s"] = time.perf_counter() - started
                figures |= _upload_timing(console, url)
            name = _most_ats(console)
            if not args.clicks_only:
                figures |= _ghost_update_timing(console, name)
            for top_n in (1, DEFAULT_TOP_N):
                moving = _click_timing(console, url, name, args.clicks, top_n)
                figures |= {
                    f"{k}_top{top_n}_robot_moving": v for k, v in moving.items() if k != "clicks"
                }
            if console.demo is not None:
                console.demo.stop()  # the arm settles: the same clicks with a still robot
                time.sleep(3.0)
            still = _click_timing(console, url, name, args.clicks, 1)
            figures |= {f"{k}_top1_robot_still": v for k, v in still.items() if k != "clicks"}
            figures["clicks"] = still["clicks"]
        finally:
            server.should_exit = True
    print("console figures (medians where repeated):")
    for name, value in figures.items():
        print(f"  {name:44s} {value:10.2f}")
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
