"""Whether the arm can take the hand to an AT: pre-grasp and grasp by IK inside joint margins,
the straight approach between them without a configuration jump, and no arm link in contact.

Poses are palm poses in the arm base (torso link) frame, 4x4 m. The straight approach is
sampled every `path_step_m`: each sample is solved warm-started from the previous solution,
and a joint moving more than `max_joint_step` rad between neighbouring samples is a
configuration jump (the arm would swing its elbow or wrist over instead of following the
line). A contact check (a callable of the joint angles, e.g. sim.arm_collision) runs at every
sample. The result keeps the grasp's joint solution and the tool0 pose it gives.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.arm_ik import ArmIK, IKConfig
from mapping.arm_kinematics import ArmKinematics, KinematicsError
from sim.arm_limits import SDA5F_LIMITS, JointLimits

ContactCheck = Callable[[NDArray[np.float64]], str | None]
"""Joint angles (7,) rad -> None when the arm is clear, else what touches what."""


@dataclass(frozen=True)
class ReachabilityConfig:
    """`joint_margin` rad kept from every joint limit; `path_step_m` m between approach
    samples; `max_joint_step` rad any joint may move between samples; `restarts` IK restarts
    for the pre-grasp; `attempts` pre-grasp solutions tried (different restart seeds) when the
    approach from one fails (a contact or a jump) before an AT counts as unreachable."""

    joint_margin: float = math.radians(5.0)
    path_step_m: float = 0.01
    max_joint_step: float = 0.25
    restarts: int = 12
    attempts: int = 3

    def __post_init__(self) -> None:
        for name in ("joint_margin", "path_step_m", "max_joint_step"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise KinematicsError(f"ReachabilityConfig.{name} {value!r} invalid (> 0)")
        if not (0 <= self.restarts <= 100 and 1 <= self.attempts <= 20):
            raise KinematicsError("ReachabilityConfig: restarts 0..100 and attempts 1..20")


@dataclass(frozen=True, eq=False)
class Reachability:
    """`reachable`; `reason` why not ("" when reachable); `arm_q` (7,) rad S..T at the grasp
    (None when no grasp solution was found); `torso_T_tool0` (4x4 m) the tool0 pose `arm_q`
    gives in the torso link frame."""

    reachable: bool
    reason: str
    arm_q: tuple[float, ...] | None = None
    torso_T_tool0: NDArray[np.float64] | None = None

    def to_json(self) -> dict[str, Any]:
        """The stored form: {reachable, reason, arm_q, torso_T_tool0 (nested lists)}."""
        return {
            "reachable": self.reachable,
            "reason": self.reason,
            "arm_q": None if self.arm_q is None else list(self.arm_q),
            "torso_T_tool0": None if self.torso_T_tool0 is None else self.torso_T_tool0.tolist(),
        }

    @classmethod
    def from_json(cls, data: Any) -> Reachability:
        """Inverse of to_json; raises KinematicsError for a malformed entry."""
        try:
            arm_q = data["arm_q"]
            pose = data["torso_T_tool0"]
            result = cls(
                reachable=bool(data["reachable"]),
                reason=str(data["reason"]),
                arm_q=None if arm_q is None else tuple(float(v) for v in arm_q),
                torso_T_tool0=None if pose is None else np.asarray(pose, dtype=np.float64),
            )
        except (KeyError, TypeError, ValueError) as e:
            raise KinematicsError(f"malformed reachability entry: {e}") from e
        if result.arm_q is not None and len(result.arm_q) != SDA5F_LIMITS.joint_count:
            raise KinematicsError("reachability arm_q must hold 7 joint angles (rad)")
        if result.torso_T_tool0 is not None and result.torso_T_tool0.shape != (4, 4):
            raise KinematicsError("reachability torso_T_tool0 must be 4x4")
        return result


def shrink_limits(limits: JointLimits, margin: float) -> JointLimits:
    """`limits` with `margin` rad taken off both ends of every joint's range."""
    if any(u - lo <= 2.0 * margin for lo, u in zip(limits.lower, limits.upper, strict=True)):
        raise KinematicsError(f"a joint margin of {margin} rad leaves a joint no range")
    return JointLimits(
        names=limits.names,
        lower=tuple(v + margin for v in limits.lower),
        upper=tuple(v - margin for v in limits.upper),
        velocity=limits.velocity,
    )


class ReachabilityChecker:
    """Checks ATs for one arm and hand mounting: `tool0_T_palm` (4x4), `limits` (the margins
    are taken off them), `config`. Stateless between calls."""

    def __init__(
        self,
        tool0_T_palm: ArrayLike,
        limits: JointLimits = SDA5F_LIMITS,
        config: ReachabilityConfig | None = None,
    ) -> None:
        self.config = config or ReachabilityConfig()
        self.limits = shrink_limits(limits, self.config.joint_margin)
        self.kinematics = ArmKinematics(tool0_T_tool=tool0_T_palm)
        self._tool0 = ArmKinematics()
        self._solvers = [
            ArmIK(
                self.limits,
                config=IKConfig(restarts=self.config.restarts, restart_seed=seed),
                kinematics=self.kinematics,
            )
            for seed in range(self.config.attempts)
        ]
        self._follow = ArmIK(self.limits, config=IKConfig(restarts=0), kinematics=self.kinematics)

    def check(
        self,
        base_T_pregrasp: ArrayLike,
        base_T_grasp: ArrayLike,
        q_seed: ArrayLike,
        contact: ContactCheck | None = None,
    ) -> Reachability:
        """Reachability of the approach from `base_T_pregrasp` to `base_T_grasp` (palm, 4x4)."""
        grasp = np.asarray(base_T_grasp, dtype=np.float64)
        pregrasp = np.asarray(base_T_pregrasp, dtype=np.float64)
        reasons = []
        for solver in self._solvers:
            start = solver.solve(pregrasp, q_seed)
            if not start.reachable:
                # Its random restarts have searched the joint space already: more seeds would
                # repeat that search (the slow case: every restart runs to its iteration cap).
                reasons.append(f"pre-grasp pose: {start.reason}")
                break
            outcome = self._follow_line(np.array(start.q), pregrasp, grasp, contact)
            if isinstance(outcome, Reachability):
                return outcome
            reasons.append(outcome)
            q_seed = np.random.default_rng(len(reasons)).uniform(
                self.limits.lower, self.limits.upper
            )
        return Reachability(False, reasons[-1] if reasons else "no attempt")

    def _follow_line(
        self,
        q: NDArray[np.float64],
        pregrasp: NDArray[np.float64],
        grasp: NDArray[np.float64],
        contact: ContactCheck | None,
    ) -> Reachability | str:
        length = float(np.linalg.norm(grasp[:3, 3] - pregrasp[:3, 3]))
        count = max(1, math.ceil(length / self.config.path_step_m))
        if contact is not None and (hit := contact(q)):
            return f"at the pre-grasp pose: {hit}"
        for k in range(1, count + 1):
            s = k / count
            pose = pregrasp.copy()
            pose[:3, 3] = (1.0 - s) * pregrasp[:3, 3] + s * grasp[:3, 3]
            if k == count:
                pose = grasp
            step = self._follow.solve(pose, q)
            if not step.reachable:
                return f"approach at {s * length * 1e3:.0f} mm: {step.reason}"
            q_next = np.array(step.q)
            jump = float(np.abs(q_next - q).max())
            if jump > self.config.max_joint_step:
                joint = self.limits.names[int(np.argmax(np.abs(q_next - q)))]
                return (
                    f"configuration jump on the approach at {s * length * 1e3:.0f} mm: joint "
                    f"{joint} moves {jump:.2f} rad in {length / count * 1e3:.0f} mm"
                )
            q = q_next
            if contact is not None and (hit := contact(q)):
                return f"approach at {s * length * 1e3:.0f} mm: {hit}"
        return Reachability(True, "", tuple(float(v) for v in q), self._tool0.forward(q))


__all__ = [
    "ContactCheck",
    "Reachability",
    "ReachabilityChecker",
    "ReachabilityConfig",
    "shrink_limits",
]
