"""Reachability of stored ATs in the current cell: computed per component, on a background
thread, stored per AT (server/storage/cell_store.py) under the cell's key."""

from __future__ import annotations

import hashlib
import logging
import queue
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from mapping.reachability import Reachability, ReachabilityChecker, ReachabilityConfig
from operator_ui.cell import CellLayout
from server.jobs.generation_scene import scene_spec_for_component
from server.storage import Store
from server.storage.cell_store import CellStore
from sim.affordance_template import AffordanceTemplate
from sim.arm_collision import ArmCollisionWorld
from sim.arm_urdf import ARM_MODEL_ID
from sim.scene_spec import SceneSpec
from sim.transforms import invert

logger = logging.getLogger(__name__)

EventCallback = Callable[[dict[str, Any]], None]


def cell_key(cell: CellLayout, config: ReachabilityConfig) -> str:
    """Identifies what a reachability depends on: the arm base in the appliance frame, the hand
    mounting, the arm model and the check's settings (poses rounded to 1 um / 1e-6)."""
    digest = hashlib.sha256(ARM_MODEL_ID.encode())
    for matrix in (cell.appliance_T_base, cell.tool0_T_palm):
        digest.update(np.round(np.asarray(matrix, dtype=np.float64), 6).tobytes())
    digest.update(repr(config).encode())
    return digest.hexdigest()[:16]


def check_templates(
    spec: SceneSpec,
    cell: CellLayout,
    templates: Sequence[AffordanceTemplate],
    checker: ReachabilityChecker,
    progress: Callable[[int, int], None] | None = None,
) -> list[Reachability]:
    """Reachability of `templates` of the part of generation scene `spec` (appliance frame)
    in `cell`, in order: the arm's links checked against the housing and every part."""
    appliance_T_base = cell.appliance_T_base
    base_T_object = invert(appliance_T_base) @ spec.target.world_T_body
    results = []
    with ArmCollisionWorld.for_scene(spec, str(cell.arm_urdf_path), appliance_T_base) as world:

        def contact(q: np.ndarray) -> str | None:
            found = world.first_contact(q)
            return None if found is None else found.describe()

        for done, template in enumerate(templates, start=1):
            grasp = base_T_object @ template.object_T_palm
            pregrasp = base_T_object @ template.approach.object_T_pregrasp
            results.append(checker.check(pregrasp, grasp, cell.home_arm_positions, contact))
            if progress is not None:
                progress(done, len(templates))
    return results


def compute_component(
    store: Store,
    cell: CellLayout,
    component_id: int,
    checker: ReachabilityChecker,
    progress: Callable[[int, int], None] | None = None,
) -> dict[int, Reachability]:
    """Reachability of every AT of the component's latest set (by database id); {} for a
    free-standing part (it has no place in the cell) or a component without ATs."""
    component = store.get_component(component_id)
    record = store.latest_at_set_record(component_id)
    if component.appliance_id is None or record is None:
        return {}
    spec = scene_spec_for_component(store, component_id)
    results = check_templates(spec, cell, record.at_set.templates, checker, progress)
    return dict(zip(record.at_ids, results, strict=True))


class ReachabilityRunner:
    """One background thread computing components' reachability for the cell it is given.

    `on_event(dict)` is called from that thread with {"type": "reachability", "component_id",
    "done", "total"} as ATs are checked and {"type": "reachability_done", "component_id",
    "reachable", "total", "seconds"} when a component is stored.
    """

    def __init__(
        self,
        store: Store,
        cell: CellLayout,
        on_event: EventCallback | None = None,
        config: ReachabilityConfig | None = None,
    ) -> None:
        self.store = store
        self.cells = CellStore(store)
        self.config = config or ReachabilityConfig()
        self.checker = ReachabilityChecker(cell.tool0_T_palm, config=self.config)
        self._cell = cell
        self.key = cell_key(cell, self.config)
        self._on_event = on_event
        self._queue: queue.Queue[int | None] = queue.Queue()
        self._pending: set[int] = set()
        self._lock = threading.Lock()
        self._idle = threading.Condition(self._lock)
        self._thread: threading.Thread | None = None

    @property
    def cell(self) -> CellLayout:
        return self._cell

    def set_cell(self, cell: CellLayout) -> None:
        """Use `cell` from now on (stored results for the old cell stay under its key)."""
        with self._lock:
            self._cell = cell
            self.checker = ReachabilityChecker(cell.tool0_T_palm, config=self.config)
            self.key = cell_key(cell, self.config)

    def start(self) -> None:
        if self._thread is None:
            self._thread = threading.Thread(
                target=self._loop, name="atconsole-reachability", daemon=True
            )
            self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        self._queue.put(None)
        if self._thread is not None:
            self._thread.join(timeout)

    def request(self, component_id: int) -> bool:
        """Queue the component unless it is queued already; True if queued now."""
        with self._lock:
            if component_id in self._pending:
                return False
            self._pending.add(component_id)
        self._queue.put(component_id)
        return True

    def wait_idle(self, timeout: float | None = None) -> bool:
        """Block until nothing is queued or running; False on timeout."""
        with self._idle:
            return self._idle.wait_for(lambda: not self._pending, timeout)

    def known(self, at_ids: list[int]) -> dict[int, Reachability]:
        """Stored reachability of `at_ids` for the current cell."""
        return self.cells.reachability(at_ids, self.key)

    def _loop(self) -> None:
        while (component_id := self._queue.get()) is not None:
            try:
                self._run(component_id)
            except Exception:  # a broken component must not stop the others
                logger.exception("reachability of component %d failed", component_id)
            finally:
                with self._idle:
                    self._pending.discard(component_id)
                    self._idle.notify_all()

    def _run(self, component_id: int) -> None:
        with self._lock:
            cell, checker, key = self._cell, self.checker, self.key
        started = time.perf_counter()

        def progress(done: int, total: int) -> None:
            self._emit(
                {"type": "reachability", "component_id": component_id, "done": done, "total": total}
            )

        results = compute_component(self.store, cell, component_id, checker, progress)
        for at_id, result in results.items():
            self.cells.set_reachability(at_id, key, result)
        seconds = time.perf_counter() - started
        reachable = sum(r.reachable for r in results.values())
        logger.info(
            "reachability of component %d: %d of %d ATs reachable (%.1f s)",
            component_id,
            reachable,
            len(results),
            seconds,
        )
        self._emit(
            {
                "type": "reachability_done",
                "component_id": component_id,
                "reachable": reachable,
                "total": len(results),
                "seconds": seconds,
            }
        )

    def _emit(self, event: dict[str, Any]) -> None:
        if self._on_event is not None:
            try:
                self._on_event(event)
            except Exception:
                logger.exception("reachability event handler failed")


__all__ = ["ReachabilityRunner", "cell_key", "check_templates", "compute_component"]
