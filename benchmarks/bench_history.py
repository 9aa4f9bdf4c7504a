"""History reads at scale: the list routes (trials a page at a time, of one AT, success rates,
the CSV export, jobs, episodes) timed on a console whose database holds `--trials` extraction
trials (default 100,000, with a hundredth as many jobs and episodes), on SQLite and PostgreSQL.

    python benchmarks/bench_history.py [--trials 100000] [--repeat 15]
        [--backends sqlite,postgresql] [--postgres-url URL] [--json PATH]

The console is the real app under TestClient (routes, store, database); PostgreSQL is a
throwaway server of its own (tests/support/postgres.py) unless `--postgres-url` names an empty
database. Every answer is checked (status, row counts) before it is timed. Prints the median
and the 95th percentile per route in ms; timings are only meaningful on an otherwise idle
machine.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from sqlalchemy import insert  # noqa: E402

from server.storage import Store  # noqa: E402
from server.storage.episode_store import EpisodeStore  # noqa: E402
from server.storage.models import (  # noqa: E402
    EpisodeRow,
    ExtractionTrialRow,
    GenerationJobRow,
    utc_now,
)

ATS_PER_PART = 20
BATCH = 5000


def seed(url: str, data_dir: Path, trials: int, seed_value: int = 0) -> dict[str, Any]:
    """The shipped appliance, 20 ATs per part, `trials` trials spread over the ATs (a fixed
    success pattern), trials // 100 done jobs and closed episodes. Returns what it stored."""
    from assets import asset_path
    from tests.support.store_samples import component_id, sample_at_set

    store = Store(url, data_dir)
    try:
        store.add_appliance_from_file(asset_path("appliances", "microwave", "microwave.yaml"))
        at_ids: list[int] = []
        for part in ("A", "B", "C"):
            cid = component_id(store, part)
            at_set = sample_at_set(part, ATS_PER_PART, seed=seed_value)
            at_ids += store.save_at_set(cid, None, at_set).at_ids
        rng = np.random.default_rng(seed_value)
        chosen = rng.integers(0, len(at_ids), size=trials)
        success = rng.random(trials) < 0.7
        history = max(trials // 100, 1)
        components = [c.id for c in store.list_components()]  # before the write transaction
        with store.engine.begin() as c:
            for start in range(0, trials, BATCH):
                rows = [
                    {"at_id": at_ids[int(chosen[k])], "success": bool(success[k]), "note": ""}
                    for k in range(start, min(start + BATCH, trials))
                ]
                c.execute(insert(ExtractionTrialRow), rows)
            c.execute(
                insert(GenerationJobRow),
                [
                    {"component_id": components[k % 3], "status": "done", "trials_total": 30,
                     "trials_done": 30, "message": "bench"}
                    for k in range(history)
                ],
            )  # fmt: skip
            c.execute(
                insert(EpisodeRow),
                [
                    {"directory": f"episodes/bench-{k}", "operator": "bench", "complete": True,
                     "counts": {}, "samples": 0, "frames": 0, "duration_s": 0.0,
                     "ended_at": utc_now()}  # closed: an open one is recovered at start
                    for k in range(history)
                ],
            )  # fmt: skip
        assert EpisodeStore(store).open_episodes() == []
        return {
            "trials": trials,
            "successes": int(success.sum()),
            "at_ids": at_ids,
            "per_at": int(np.bincount(chosen, minlength=len(at_ids))[0]),
            "jobs": history,
            "episodes": history,
        }
    finally:
        store.close()


def timed(call: Callable[[], Any], repeat: int) -> dict[str, float]:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        call()
        times.append((time.perf_counter() - start) * 1000.0)
    return {
        "median_ms": statistics.median(times),
        "p95_ms": float(np.percentile(times, 95)),
        "runs": repeat,
    }


def time_routes(url: str, data_dir: Path, seeded: dict[str, Any], repeat: int) -> dict[str, Any]:
    from fastapi.testclient import TestClient

    from server.core.settings import Settings
    from server.web.app import create_app

    settings = Settings(data_dir=data_dir, database_url=url, demo_motion=False)
    with TestClient(create_app(settings), base_url="http://127.0.0.1:8000") as client:
        console = client.app.state.console
        console.cell_state.runner.wait_idle(600.0)  # the ATs' reachability, then quiet
        first_page = client.get("/api/trials", params={"limit": 100}).json()
        middle = first_page["trials"][-1]["id"] - seeded["trials"] // 2
        at_id = seeded["at_ids"][0]

        def check(path: str, params: dict[str, Any], ok: Callable[[Any], bool]) -> Callable:
            def call() -> None:
                response = client.get(path, params=params)
                assert response.status_code == 200, (path, response.status_code, response.text)
                assert ok(response), (path, params)

            return call

        routes = {
            "trials first page (100)": check(
                "/api/trials", {"limit": 100}, lambda r: len(r.json()["trials"]) == 100
            ),
            "trials page in the middle (100)": check(
                "/api/trials", {"limit": 100, "before": middle},
                lambda r: r.json()["trials"][0]["id"] == middle - 1,
            ),
            "trials of one AT (100)": check(
                "/api/trials", {"limit": 100, "at_id": at_id},
                lambda r: len(r.json()["trials"]) == min(100, seeded["per_at"]),
            ),
            "success rates (all trials)": check(
                "/api/trials/rates", {},
                lambda r: sum(q["count"] for q in r.json()["per_quality"].values())
                == seeded["trials"],
            ),
            "jobs first page (50)": check(
                "/api/jobs", {"limit": 50}, lambda r: len(r.json()) == min(50, seeded["jobs"])
            ),
            "episodes first page (100)": check(
                "/api/demos", {"limit": 100},
                lambda r: len(r.json()["episodes"]) == min(100, seeded["episodes"]),
            ),
        }  # fmt: skip
        results = {name: timed(call, repeat) for name, call in routes.items()}
        csv_call = check(
            "/api/trials.csv", {}, lambda r: r.text.count("\n") == seeded["trials"] + 1
        )
        results["CSV export (all trials)"] = timed(csv_call, max(1, repeat // 5))
    return results


def run_backend(
    backend: str, trials: int, repeat: int, postgres_url: str | None, work: Path
) -> dict[str, Any]:
    server = None
    if backend == "sqlite":
        url = f"sqlite:///{work / 'bench.db'}"
    elif postgres_url:
        url = postgres_url
    else:
        from tests.support.postgres import PostgresServer

        server = PostgresServer()
        server.start()
        url = server.url(server.create_database())
    try:
        start = time.perf_counter()
        seeded = seed(url, work / "data", trials)
        seeded_s = time.perf_counter() - start
        routes = time_routes(url, work / "data", seeded, repeat)
        return {"trials": trials, "seed_s": seeded_s, "routes": routes}
    finally:
        if server is not None:
            server.remove()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=100_000)
    parser.add_argument("--repeat", type=int, default=15)
    parser.add_argument("--backends", default="sqlite,postgresql")
    parser.add_argument("--postgres-url", default=None, help="an empty database to use instead")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args(argv)
    if args.trials < 100 or args.repeat < 1:
        parser.error("--trials must be at least 100 and --repeat at least 1")
    report: dict[str, Any] = {}
    for backend in args.backends.split(","):
        if backend not in ("sqlite", "postgresql"):
            parser.error(f"unknown back end {backend!r} (sqlite, postgresql)")
        with tempfile.TemporaryDirectory(prefix=f"bench-history-{backend}-") as work:
            report[backend] = run_backend(
                backend, args.trials, args.repeat, args.postgres_url, Path(work)
            )
        print(f"{backend}: {args.trials} trials (seeded in {report[backend]['seed_s']:.1f} s)")
        for name, t in report[backend]["routes"].items():
            print(f"  {name:34s} median {t['median_ms']:8.1f} ms   p95 {t['p95_ms']:8.1f} ms")
    if args.json:
        args.json.write_text(json.dumps(report, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
