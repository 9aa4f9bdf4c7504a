"""The Teleoperation panel's latency sparkline on a real viser server."""

from __future__ import annotations

import numpy as np
import viser

from operator_ui.latency_sparkline import HISTORY, LatencySparkline


def test_sparkline_keeps_p50_and_p99_of_the_paths_that_report() -> None:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        with server.gui.add_folder("Teleoperation") as folder:
            pass
        sparkline = LatencySparkline(server.gui, folder)
        sparkline.add({"running": False, "latency_ms": {}}, 0.0)
        assert sparkline.plot is None  # nothing to show while stopped
        glove = {"glove_to_hand": {"p50_ms": 0.9, "p99_ms": 2.1}}
        for i in range(HISTORY + 5):
            sparkline.add({"running": True, "latency_ms": glove}, 10.0 + 0.25 * i)
        x, p50, p99 = sparkline.plot.data  # the glove path only: no camera on this loop
        assert len(x) == HISTORY and x[-1] == 0.25 * (HISTORY + 4)  # the last HISTORY samples
        assert np.all(p50 == 0.9) and np.all(p99 == 2.1)
        camera = {"camera_to_arm": {"p50_ms": 14.0, "p99_ms": 22.0}}
        first = sparkline.plot
        sparkline.add({"running": True, "latency_ms": glove | camera}, 50.0)
        assert sparkline.plot is not first and len(sparkline.plot.data) == 5  # a path joined
        assert [float(c[-1]) for c in sparkline.plot.data[1:]] == [0.9, 2.1, 14.0, 22.0]
    finally:
        server.stop()
