"""Guidance onto a locked AT: wrist pose error, per-actuator pulse error and the "aligned" cue.

Pure functions: poses and pulses in, a frozen readout out; the panel text is made from it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from operator_ui.errors import OperatorUiError
from sim.hand_spec import ACTUATOR_NAMES, ACTUATORS
from sim.transforms import is_rigid_transform, rotation_angle_between

POSITION_TOLERANCE_M = 0.010
"""Aligned needs the palm origin closer than this to the target's (m)."""
ORIENTATION_TOLERANCE_RAD = math.radians(5.0)
"""Aligned needs the relative palm rotation smaller than this (rad; 5 deg)."""
FLEXION_TOLERANCE_PULSES = 150
"""Aligned needs every flexion actuator within this many pulses of the target (5 % of the 3000
pulse stroke). Thumb yaw and roll errors are reported but do not gate the cue."""

FLEXION_ACTUATORS: tuple[int, ...] = tuple(
    i for i, a in enumerate(ACTUATORS) if a.name.endswith("_flex")
)


THUMB_ACTUATORS: tuple[int, ...] = tuple(
    i for i, a in enumerate(ACTUATORS) if not a.name.endswith("_flex")
)
THUMB_TOLERANCE_PULSES = 150
"""The approach needs thumb yaw and roll within this many pulses of the AT's (10 % of 1500)."""
APPROACH_PATH_TOLERANCE_M = 0.010
"""On the approach the palm stays within this distance (m) of the straight approach line."""

STAGE_APPROACH = "approach"  # wrist to the pre-grasp pose, pre-shape and thumb set
STAGE_MOVE_IN = "move in"  # along the approach line to the grasp pose, hand still pre-shaped
STAGE_CLOSE = "close"  # aligned: close the hand to the commanded pulses
STAGE_COMPLETE = "complete"  # grasp complete


@dataclass(frozen=True)
class GuidanceReadout:
    """How far the live robot is from the target AT.

    `position_error` (3,) m = target - live palm origin, vis frame (the way to move);
    `position_error_norm` m; `orientation_error` rad in [0, pi]; `pulse_error` (7,) int =
    target - live pulses, eq. 3 order; `aligned` when all tolerances above hold.
    """

    position_error: NDArray[np.float64]
    position_error_norm: float
    orientation_error: float
    pulse_error: tuple[int, ...]
    position_ok: bool
    orientation_ok: bool
    fingers_ok: bool
    aligned: bool
    stage: str = STAGE_CLOSE


def _pose(value: ArrayLike, name: str) -> NDArray[np.float64]:
    pose = np.asarray(value, dtype=np.float64)
    if not is_rigid_transform(pose, atol=1e-5):
        raise OperatorUiError(f"{name}: expected a finite 4x4 rigid transform")
    return pose


def _pulses(value: Sequence[int], name: str) -> NDArray[np.int64]:
    pulses = np.asarray(value)
    if pulses.shape != (len(ACTUATORS),) or not np.all(np.isfinite(pulses)):
        raise OperatorUiError(f"{name}: expected {len(ACTUATORS)} pulses in eq. 3 order")
    return np.rint(pulses).astype(np.int64)


def guidance(
    vis_T_palm_live: ArrayLike,
    live_pulses: Sequence[int],
    target_vis_T_palm: ArrayLike,
    target_actuation: Sequence[int],
) -> GuidanceReadout:
    """Errors of the live palm pose (4x4, vis frame) and pulses (7,) against a target AT."""
    live = _pose(vis_T_palm_live, "vis_T_palm_live")
    target = _pose(target_vis_T_palm, "target_vis_T_palm")
    pulse_error = _pulses(target_actuation, "target_actuation") - _pulses(
        live_pulses, "live_pulses"
    )
    position_error = target[:3, 3] - live[:3, 3]
    norm = float(np.linalg.norm(position_error))
    angle = rotation_angle_between(live, target)
    flexion = np.abs(pulse_error[list(FLEXION_ACTUATORS)])
    position_ok = norm < POSITION_TOLERANCE_M
    orientation_ok = angle < ORIENTATION_TOLERANCE_RAD
    fingers_ok = bool(np.all(flexion <= FLEXION_TOLERANCE_PULSES))
    return GuidanceReadout(
        position_error=position_error,
        position_error_norm=norm,
        orientation_error=angle,
        pulse_error=tuple(int(v) for v in pulse_error),
        position_ok=position_ok,
        orientation_ok=orientation_ok,
        fingers_ok=fingers_ok,
        aligned=position_ok and orientation_ok and fingers_ok,
    )


def pregrasp_pose(target_vis_T_palm: ArrayLike, standoff_m: float) -> NDArray[np.float64]:
    """The pre-grasp palm pose (4x4): the target's, `standoff_m` m back along its palm normal."""
    pregrasp = np.array(target_vis_T_palm, dtype=np.float64)
    pregrasp[:3, 3] -= standoff_m * pregrasp[:3, 2]
    return pregrasp


def staged_guidance(
    vis_T_palm_live: ArrayLike,
    live_pulses: Sequence[int],
    target_vis_T_palm: ArrayLike,
    standoff_m: float,
    preshape_actuation: Sequence[int],
    commanded_actuation: Sequence[int],
) -> GuidanceReadout:
    """Two-stage guidance onto an AT: approach (palm to the pre-grasp pose `standoff_m` m back
    along the target palm's normal, fingers in the pre-shape, thumb yaw and roll set), move in
    (along the approach line, still pre-shaped), then close (flexion to the commanded pulses,
    which include the preload) until complete. The stage follows from the live state alone."""
    live = _pose(vis_T_palm_live, "vis_T_palm_live")
    target = _pose(target_vis_T_palm, "target_vis_T_palm")
    pregrasp = pregrasp_pose(target, standoff_m)
    at_grasp = guidance(live, live_pulses, target, commanded_actuation)
    if at_grasp.position_ok and at_grasp.orientation_ok:
        stage = STAGE_COMPLETE if at_grasp.fingers_ok else STAGE_CLOSE
        return replace(at_grasp, stage=stage, aligned=True)
    # Not at the grasp pose: is the palm on the approach line, oriented, fingers pre-shaped?
    preshaped = guidance(live, live_pulses, target, preshape_actuation)
    behind = float((target[:3, 3] - live[:3, 3]) @ target[:3, 2])  # m along the approach
    off_line = target[:3, 3] - live[:3, 3] - behind * target[:3, 2]
    thumb_ok = bool(
        np.all(
            np.abs(np.asarray(preshaped.pulse_error)[list(THUMB_ACTUATORS)])
            <= THUMB_TOLERANCE_PULSES
        )
    )
    on_line = (
        -POSITION_TOLERANCE_M <= behind <= standoff_m + POSITION_TOLERANCE_M
        and float(np.linalg.norm(off_line)) < APPROACH_PATH_TOLERANCE_M
        and preshaped.orientation_ok
        and preshaped.fingers_ok
        and thumb_ok
    )
    if on_line:
        return replace(preshaped, stage=STAGE_MOVE_IN, aligned=False)
    to_pregrasp = guidance(live, live_pulses, pregrasp, preshape_actuation)
    return replace(
        to_pregrasp,
        stage=STAGE_APPROACH,
        fingers_ok=to_pregrasp.fingers_ok and thumb_ok,
        aligned=False,
    )


_STAGE_HEADS = {
    STAGE_APPROACH: "### Stage 1 of 2: approach — palm to the pre-grasp pose, hand pre-shaped",
    STAGE_MOVE_IN: "### Stage 1 of 2: move in along the approach, keep the pre-shape",
    STAGE_CLOSE: "### ALIGNED — stage 2 of 2: close the hand",
    STAGE_COMPLETE: "### GRASP COMPLETE — extract along the extraction direction",
}


def _mark(ok: bool) -> str:
    """A pass/fail mark that renders without an emoji font."""
    return "[OK]" if ok else "[NO]"


def format_guidance(readout: GuidanceReadout | None) -> str:
    """Markdown for the guidance panel (mm, deg, pulses); a hint when no target is locked."""
    if readout is None:
        return "**Guidance** — click a ghost hand to lock it as the target."
    dx, dy, dz = (1000.0 * readout.position_error).tolist()
    staged = readout.stage != STAGE_CLOSE or readout.aligned
    head = _STAGE_HEADS.get(readout.stage, "### Guidance") if staged else "### Guidance"
    # One list item per check: the panel's markdown does not keep bare line breaks.
    lines = [
        head,
        "",
        f"- {_mark(readout.position_ok)} **Position** {1000 * readout.position_error_norm:.1f} "
        f"mm (move x {dx:+.0f} mm, y {dy:+.0f} mm, z {dz:+.0f} mm; tol "
        f"{1000 * POSITION_TOLERANCE_M:.0f} mm)",
        f"- {_mark(readout.orientation_ok)} **Orientation** "
        f"{math.degrees(readout.orientation_error):.1f}° (tol "
        f"{math.degrees(ORIENTATION_TOLERANCE_RAD):.0f}°)",
        f"- {_mark(readout.fingers_ok)} **Fingers** (target − live, pulses; tol "
        f"±{FLEXION_TOLERANCE_PULSES})",
        "",
        "| actuator | error |",
        "|---|---:|",
    ]
    for i, (name, error) in enumerate(zip(ACTUATOR_NAMES, readout.pulse_error, strict=True)):
        gated = i in FLEXION_ACTUATORS
        flag = _mark(abs(error) <= FLEXION_TOLERANCE_PULSES) if gated else "·"
        lines.append(f"| {flag} {name} | {error:+d} |")
    return "\n".join(lines)
