"""Alignment onto a locked AT, for the gauges and for scripts: pose errors in the approach frame,
per-finger closure against the AT's commanded posture and the stage of the grasp.

Pure, like `operator_ui.guidance` (whose tolerances and approach logic it reuses; a module of
its own because guidance.py is at its size limit): poses and pulses in, a frozen `Alignment`
out. `Alignment.as_dict()` is what `GET /api/teleop` returns as `alignment`.

The approach frame is the locked AT's palm frame: its z axis is the approach direction (the
pre-grasp pose sits `standoff_m` back along -z), x and y are lateral. Errors are "goal - live"
expressed in that frame, so +z means "move in further".
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from operator_ui.errors import OperatorUiError
from operator_ui.guidance import (
    FLEXION_ACTUATORS,
    FLEXION_TOLERANCE_PULSES,
    ORIENTATION_TOLERANCE_RAD,
    POSITION_TOLERANCE_M,
    STAGE_APPROACH,
    _pose,
    _pulses,
    pregrasp_pose,
    staged_guidance,
)
from sim.hand_spec import ACTUATORS
from sim.transforms import rotation_angle_between

STAGES: tuple[str, ...] = ("approach", "aligned", "closing", "grasped")
"""In order: palm on its way to the pre-grasp and grasp poses; palm at the grasp pose, hand
still open; flexion under way towards the AT's pulses; every flexion within tolerance."""

GOAL_PREGRASP = "pre-grasp"
GOAL_GRASP = "grasp"


@dataclass(frozen=True)
class PoseError:
    """Live palm against one goal pose: `position_mm` (x, y, z) = goal - live in the approach
    frame (mm), `distance_mm` its norm, `orientation_deg` the relative rotation (deg, [0, 180])."""

    position_mm: tuple[float, float, float]
    distance_mm: float
    orientation_deg: float

    @property
    def position_ok(self) -> bool:
        return self.distance_mm < 1000.0 * POSITION_TOLERANCE_M

    @property
    def orientation_ok(self) -> bool:
        return self.orientation_deg < math.degrees(ORIENTATION_TOLERANCE_RAD)

    @property
    def ok(self) -> bool:
        return self.position_ok and self.orientation_ok

    def as_dict(self) -> dict[str, Any]:
        return {
            "position_mm": list(self.position_mm),
            "distance_mm": self.distance_mm,
            "orientation_deg": self.orientation_deg,
            "position_ok": self.position_ok,
            "orientation_ok": self.orientation_ok,
        }


@dataclass(frozen=True)
class FingerClosure:
    """One flexion actuator: `live`, pre-shape and `commanded` pulses; `closure` is the share of
    the pre-shape -> commanded travel done (0 open as pre-shaped, 1 at the AT's posture; may
    leave [0, 1]); `ok` within FLEXION_TOLERANCE_PULSES of the commanded pulses."""

    name: str
    live: int
    preshape: int
    commanded: int
    closure: float

    @property
    def error(self) -> int:
        return self.commanded - self.live

    @property
    def ok(self) -> bool:
        return abs(self.error) <= FLEXION_TOLERANCE_PULSES

    def as_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "live": self.live,
            "preshape": self.preshape,
            "commanded": self.commanded,
            "error": self.error,
            "closure": self.closure,
            "ok": self.ok,
        }


@dataclass(frozen=True)
class Alignment:
    """The live robot against a locked AT: the stage (one of STAGES), the goal the palm is
    guided to now (GOAL_PREGRASP or GOAL_GRASP), both pose errors and the fingers' closure."""

    stage: str
    goal: str
    pregrasp: PoseError
    grasp: PoseError
    fingers: tuple[FingerClosure, ...]

    @property
    def current(self) -> PoseError:
        """The pose error to the goal of the moment."""
        return self.pregrasp if self.goal == GOAL_PREGRASP else self.grasp

    def as_dict(self) -> dict[str, Any]:
        """JSON-safe (every number finite; inputs are checked)."""
        return {
            "stage": self.stage,
            "goal": self.goal,
            "pregrasp": self.pregrasp.as_dict(),
            "grasp": self.grasp.as_dict(),
            "fingers": [f.as_dict() for f in self.fingers],
            "tolerance": {
                "position_mm": 1000.0 * POSITION_TOLERANCE_M,
                "orientation_deg": math.degrees(ORIENTATION_TOLERANCE_RAD),
                "flexion_pulses": FLEXION_TOLERANCE_PULSES,
            },
        }


def pose_error(live: NDArray[np.float64], goal: NDArray[np.float64]) -> PoseError:
    """Error of a live palm pose (4x4) to a goal pose (4x4), in the goal's frame."""
    in_goal = goal[:3, :3].T @ (goal[:3, 3] - live[:3, 3])
    mm = tuple(float(v) for v in 1000.0 * in_goal)
    return PoseError(
        position_mm=(mm[0], mm[1], mm[2]),
        distance_mm=float(1000.0 * np.linalg.norm(in_goal)),
        orientation_deg=math.degrees(rotation_angle_between(live, goal)),
    )


def _closure(live: int, preshape: int, commanded: int) -> float:
    travel = commanded - preshape
    if abs(travel) <= FLEXION_TOLERANCE_PULSES:  # no closing asked of this finger
        return 1.0 if abs(commanded - live) <= FLEXION_TOLERANCE_PULSES else 0.0
    return (live - preshape) / travel


def alignment(
    vis_T_palm_live: ArrayLike,
    live_pulses: Sequence[int],
    target_vis_T_palm: ArrayLike,
    standoff_m: float,
    preshape_actuation: Sequence[int],
    commanded_actuation: Sequence[int],
) -> Alignment:
    """The alignment of the live palm (4x4, vis) and pulses (7,) onto a target AT's grasp palm
    pose (4x4, vis), its pre-grasp standoff (m) and its pre-shape and commanded pulses (7,).

    Raises OperatorUiError for a non-finite or non-rigid pose, pulses of the wrong length or not
    finite, or a standoff that is negative or not finite."""
    if not (isinstance(standoff_m, int | float) and math.isfinite(standoff_m) and standoff_m >= 0):
        raise OperatorUiError(f"standoff_m: expected a finite distance >= 0 m, got {standoff_m!r}")
    live = _pose(vis_T_palm_live, "vis_T_palm_live")
    target = _pose(target_vis_T_palm, "target_vis_T_palm")
    pulses = _pulses(live_pulses, "live_pulses")
    preshape = _pulses(preshape_actuation, "preshape_actuation")
    commanded = _pulses(commanded_actuation, "commanded_actuation")
    fingers = tuple(
        FingerClosure(
            name=ACTUATORS[i].name.removesuffix("_flex"),
            live=int(pulses[i]),
            preshape=int(preshape[i]),
            commanded=int(commanded[i]),
            closure=_closure(int(pulses[i]), int(preshape[i]), int(commanded[i])),
        )
        for i in FLEXION_ACTUATORS
    )
    pregrasp = pose_error(live, pregrasp_pose(target, standoff_m))
    grasp = pose_error(live, target)
    if grasp.ok:
        if all(f.ok for f in fingers):
            stage = "grasped"
        elif any(
            (f.live - f.preshape) * np.sign(f.commanded - f.preshape) > FLEXION_TOLERANCE_PULSES
            for f in fingers
        ):
            stage = "closing"
        else:
            stage = "aligned"
        goal = GOAL_GRASP
    else:
        stage = "approach"
        staged = staged_guidance(live, pulses, target, standoff_m, preshape, commanded)
        goal = GOAL_PREGRASP if staged.stage == STAGE_APPROACH else GOAL_GRASP
    return Alignment(stage=stage, goal=goal, pregrasp=pregrasp, grasp=grasp, fingers=fingers)
