"""The trials panel's picture: success rate per quality level as bars, with the counts."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

CHART_SIZE_IN = (3.2, 1.8)
CHART_DPI = 100
BAR_RGB = "#37474f"


def rates_chart(levels: Sequence[tuple[str, int, int]]) -> NDArray[np.uint8]:
    """RGB image (H, W, 3) uint8: one bar per (level, trials, successes), its height the success
    rate (0-100 %), labelled "successes/trials"; a level without trials has no bar ("0/0")."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = Figure(figsize=CHART_SIZE_IN, dpi=CHART_DPI)
    canvas = FigureCanvasAgg(figure)  # off-screen, whatever matplotlib's default backend is
    axes = figure.add_subplot()
    names = [name for name, _, _ in levels]
    rates = [100.0 * s / n if n else 0.0 for _, n, s in levels]
    bars = axes.bar(names, rates, color=BAR_RGB)
    for bar, (_, n, s) in zip(bars, levels, strict=True):
        axes.annotate(
            f"{s}/{n}",
            (bar.get_x() + bar.get_width() / 2, bar.get_height()),
            ha="center",
            va="bottom",
            fontsize=8,
        )
    axes.set_ylim(0, 115)
    axes.set_ylabel("success %", fontsize=8)
    axes.tick_params(labelsize=8)
    axes.spines[["top", "right"]].set_visible(False)
    figure.tight_layout(pad=0.4)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
