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


HAND_FOLLOW_LABEL = "Hand follow"
HAND_FOLLOW_MIN_DISTANCE_M = 0.28
"""The hand-follow camera never sits closer than this to the point it looks at (m)."""
HAND_FOLLOW_RISE = 0.35
"""How much the hand-follow camera rises above the approach line, per unit of distance: it
looks along the approach and a little down, so the fingers do not hide the target."""


def hand_follow_view(
    vis_T_palm_live: ArrayLike, target_vis_T_palm: ArrayLike | None = None
) -> CameraView:
    """Looking along the approach onto the live palm and the locked target (4x4 poses, vis, m).

    The camera looks at the midpoint of the live palm origin and the target's, from behind it
    along the target palm's approach axis (its z; without a target, the live palm's), far enough
    back that both stay in view, raised a little and turned out of the way of a vertical
    approach so that "up" (+z) stays defined.
    """
    live = np.asarray(vis_T_palm_live, dtype=np.float64)
    goal = live if target_vis_T_palm is None else np.asarray(target_vis_T_palm, np.float64)
    approach = goal[:3, 2] / np.linalg.norm(goal[:3, 2])
    centre = 0.5 * (live[:3, 3] + goal[:3, 3])
    separation = float(np.linalg.norm(goal[:3, 3] - live[:3, 3]))
    distance = max(HAND_FOLLOW_MIN_DISTANCE_M, 1.6 * separation + 0.12)
    back = -approach + HAND_FOLLOW_RISE * np.array([0.0, 0.0, 1.0])
    horizontal = np.linalg.norm(back[:2])
    if horizontal < 0.3 * np.linalg.norm(back):  # a (near) vertical approach: lean back towards
        side = OPERATOR_OFFSET[:2] / np.linalg.norm(OPERATOR_OFFSET[:2])  # the operator's side
        back[:2] += 0.4 * side
    back /= np.linalg.norm(back)
    return CameraView(tuple((centre + distance * back).tolist()), tuple(centre.tolist()))
