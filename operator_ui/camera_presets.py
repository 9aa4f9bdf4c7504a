"""Camera presets of the console (per browser): operator view, top, side, focus on a part."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

OPERATOR_OFFSET = np.array([-0.15, -0.45, 0.38])  # m, from the bay centre towards the robot, up
TOP_OFFSET = np.array([-0.001, 0.0, 0.9])  # m; a hair off vertical keeps "up" defined
SIDE_OFFSET = np.array([0.0, -0.85, 0.12])  # m
FOCUS_OFFSET = np.array([-0.12, -0.22, 0.22])  # m, from the part's centre


@dataclass(frozen=True)
class CameraView:
    """Where a camera sits and looks (vis frame, m), +z up."""

    position: tuple[float, float, float]
    look_at: tuple[float, float, float]


def _view(look_at: ArrayLike, offset: np.ndarray) -> CameraView:
    target = np.asarray(look_at, dtype=np.float64)
    return CameraView(tuple((target + offset).tolist()), tuple(target.tolist()))


def bay_views(bay_centre: ArrayLike) -> dict[str, CameraView]:
    """The fixed presets around the appliance's bay centre (3,) m, by button label."""
    return {
        "Operator view": _view(bay_centre, OPERATOR_OFFSET),
        "Top": _view(bay_centre, TOP_OFFSET),
        "Side": _view(bay_centre, SIDE_OFFSET),
    }


def focus_view(part_centre: ArrayLike) -> CameraView:
    """Close on a part's centre (3,) m, from the operator's side."""
    return _view(part_centre, FOCUS_OFFSET)
