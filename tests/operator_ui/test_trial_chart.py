"""The trials bar chart: bar heights follow the success rates."""

from __future__ import annotations

import numpy as np

from operator_ui.trial_chart import rates_chart


def _bar_heights(image: np.ndarray, bars: int) -> list[int]:
    """Tallest run of bar-coloured pixels (#37474f) in each of `bars` equal column bands."""
    dark = np.all(np.abs(image.astype(int) - [0x37, 0x47, 0x4F]) < 12, axis=2)
    columns = np.flatnonzero(dark.any(axis=0))
    bands = np.array_split(np.arange(columns.min(), image.shape[1]), bars) if len(columns) else []
    return [int(dark[:, band].sum(axis=0).max()) for band in bands]


def test_bars_follow_the_rates_and_an_empty_level_has_none() -> None:
    image = rates_chart([("High", 10, 8), ("Medium", 4, 2), ("Low", 0, 0)])
    assert image.dtype == np.uint8 and image.ndim == 3 and image.shape[2] == 3
    high, medium, low = _bar_heights(image, 3)
    assert low == 0 and medium > 0
    assert abs(high / medium - 0.8 / 0.5) < 0.1  # heights in proportion to 80 % and 50 %
