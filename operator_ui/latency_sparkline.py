"""A live latency sparkline for the Teleoperation panel: p50 and p99 of each input path
(glove -> hand, camera -> arm) over the last refreshes."""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

import numpy as np
import viser

PATHS = (("glove_to_hand", "glove→hand"), ("camera_to_arm", "camera→arm"))
HISTORY = 120  # refreshes kept (30 s at the panel's 4 Hz)
SERIES_STROKES = {"glove_to_hand": ("#1565c0", "#90caf9"), "camera_to_arm": ("#2e7d32", "#a5d6a7")}


class LatencySparkline:
    """A uPlot chart added to `folder` (the last item of it): x in s since the first sample, a
    p50 and a p99 line (ms) per path that reports figures. None until a running loop does;
    rebuilt when the set of paths changes (uPlot has no gaps in its typed arrays)."""

    def __init__(self, gui: viser.GuiApi, folder: viser.GuiFolderHandle) -> None:
        self._gui, self._folder = gui, folder
        self._paths: tuple[str, ...] = ()
        self._samples: deque[tuple[float, tuple[float, ...]]] = deque(maxlen=HISTORY)
        self._t0: float | None = None
        self.plot: viser.GuiUplotHandle | None = None

    def add(self, status: Mapping[str, Any], now: float) -> None:
        """Append a status's latency figures at `now` (monotonic s) and redraw."""
        latency = status.get("latency_ms") or {}
        paths = tuple(key for key, _ in PATHS if key in latency)
        if not status.get("running") or not paths:
            return
        if paths != self._paths:
            self._rebuild(paths)
        if self._t0 is None:
            self._t0 = now
        values = [float(latency[k][q]) for k in paths for q in ("p50_ms", "p99_ms")]
        self._samples.append((now - self._t0, tuple(values)))
        x = np.array([t for t, _ in self._samples])
        columns = np.array([v for _, v in self._samples]).T
        assert self.plot is not None
        self.plot.data = (x, *columns)

    def _rebuild(self, paths: tuple[str, ...]) -> None:
        if self.plot is not None:
            self.plot.remove()
        self._paths, self._t0 = paths, None
        self._samples.clear()
        labels = dict(PATHS)
        series: list[dict[str, Any]] = [{"label": "s"}]
        for key in paths:
            p50, p99 = SERIES_STROKES[key]
            series += [
                {"label": f"{labels[key]} p50 ms", "stroke": p50, "width": 1.5},
                {"label": f"{labels[key]} p99 ms", "stroke": p99, "width": 1.5},
            ]
        with self._folder:
            self.plot = self._gui.add_uplot(
                data=tuple(np.zeros(1) for _ in series),
                series=tuple(series),  # type: ignore[arg-type]
                title="latency (ms)",
                height=140,
            )
