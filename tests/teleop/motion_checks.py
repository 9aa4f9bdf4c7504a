"""What an arm executed, checked against the safety limits: segment velocities, the limiter's
discrete acceleration between abutting segments, and the gaps where the arm stood still."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drivers.arm.trajectory_player import JointSegment
from server.safety.limits import SafetyLimits

GAP_S = 1e-3  # a later start than this after the previous segment's end is a stop


@dataclass(frozen=True)
class ExecutedMotion:
    """Worst figures over the segments: velocity and acceleration as a share of their limits
    (1.0 = at the limit), and the stops between segments."""

    segments: int
    moving_segments: int
    velocity_ratio: float
    acceleration_ratio: float  # over abutting segments and starts from rest
    gaps: int  # the arm stood still between two segments
    late_starts: int  # ... and the next one moved at once (a point that came too late)
    stops: int  # a moving segment followed at once by a still one (a hold or a restart)
    worst: str = ""  # the transition with the largest acceleration, for messages


def segment_velocity(segment: JointSegment) -> np.ndarray:
    return np.subtract(segment.end, segment.start) / segment.duration


def executed_motion(
    segments: Sequence[JointSegment], limits: SafetyLimits, after: float = -np.inf
) -> ExecutedMotion:
    """Figures over the segments starting after `after` (monotonic s).

    Acceleration is the limiter's own discretisation: (v_k - v_(k-1)) / d_k between a segment
    and the one it abuts (the arm does not stop in between), and from rest (v_(k-1) = 0) for
    the first moving segment after a stop. A gap followed directly by a moving segment is a
    point that reached the arm after it had stopped: counted in `late_starts`, its jump from
    rest is left out of the acceleration figure (the limiter never approved it). A moving
    segment followed by a still one is a stop at the last point (a hold, or the writer
    restarting the limiter from rest): counted in `stops`, like a hold it is not limited.
    """
    chosen = [s for s in segments if s.t0 >= after]
    v_limit = limits.velocity_scale * np.asarray(limits.arm.velocity)
    v_ratio = a_ratio = 0.0
    gaps = moving = late = stops = 0
    worst = ""
    previous: JointSegment | None = None
    for segment in chosen:
        v = segment_velocity(segment)
        is_moving = bool(np.any(np.abs(v) > 1e-9))
        moving += is_moving
        v_ratio = max(v_ratio, float(np.max(np.abs(v) / v_limit)))
        v_before = np.zeros_like(v)
        checked = previous is not None
        if previous is not None:
            if segment.t0 - previous.t_end > GAP_S:
                gaps += 1
                if is_moving:
                    late += 1
                    checked = False
            else:
                v_before = segment_velocity(previous)
                if not is_moving and np.any(np.abs(v_before) > 1e-9):
                    stops += 1
                    checked = False
        if checked:
            accel = np.abs(v - v_before) / segment.duration
            ratio = float(np.max(accel)) / limits.max_joint_acceleration
            if ratio > a_ratio:
                a_ratio = ratio
                gap = segment.t0 - previous.t_end if previous is not None else 0.0
                worst = (f"segment {len(chosen) and chosen.index(segment)}: gap {gap * 1e3:.2f} "
                         f"ms, d {previous.duration * 1e3:.2f} -> {segment.duration * 1e3:.2f} "
                         f"ms, v {np.round(v_before, 4)} -> {np.round(v, 4)}")  # fmt: skip
        previous = segment
    return ExecutedMotion(len(chosen), moving, v_ratio, a_ratio, gaps, late, stops, worst)
