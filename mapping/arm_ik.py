"""7-DOF inverse kinematics: damped least squares with joint-limit avoidance in the null space.

One iteration at joint angles q (rad), with the tool pose (p, R) and Jacobian J = U S V^T
(6 x 7, rows [v; w] in the base frame, mapping/arm_kinematics.py):

    e   = [p* - p; log(R* R^T)]                   task error, clamped per iteration
    l^2 = 0 if s_min >= eps, else (1 - (s_min / eps)^2) l_max^2    (adaptive damping)
    dq  = V diag(s / (s^2 + l^2)) U^T e                            (damped least squares)
        + (I - V V^T) z                            (secondary task in the null space of J)
    z   = -k grad H(q),   x_i = (q_i - mid_i) / half_range_i
    H(q) = sum_i 1 / (2 (1 - x_i^2))     ("barrier", default), or 1/2 sum_i x_i^2 ("quadratic")

so the redundant degree of freedom is spent pulling joints towards the middle of their range;
both costs have the same gradient near the middle, the barrier's grows without bound towards
a limit (x_i^2 is capped at 0.99 and each |z_i| at `max_joint_step`).
The step is scaled down to at most `max_joint_step` rad per joint and q is clipped to the
limits after every step. A joint resting on a limit that the step would push further out is
locked for that step (its Jacobian column zeroed and the step solved again), so the other
joints take up the motion. Converged when the position and orientation errors are both within
tolerance; since q is always clipped, a converged q is inside the limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from mapping.arm_kinematics import ArmKinematics, KinematicsError
from sim.arm_chain import ARM_LINKS
from sim.arm_limits import SDA5F_LIMITS, JointLimits
from sim.arm_urdf import tool0_T_palm
from sim.transforms import Matrix4

_PALM_TOOL = tool0_T_palm()
_PALM_TOOL.flags.writeable = False
_RAD_TO_M = 0.1  # weight of orientation error (m per rad) when comparing attempts
_PROGRESS = 1e-3  # relative decrease of that cost that counts as progress


@dataclass(frozen=True)
class IKConfig:
    """Solver settings.

    Tolerances: `position_tolerance` m, `orientation_tolerance` rad. `max_iterations` per
    attempt; `min_iterations` steps are always taken (1 by default, so a warm start that is
    already within tolerance still gets one refining step with the null-space term).
    `max_linear_step` m and `max_angular_step` rad clamp the task error per iteration;
    `max_joint_step` rad bounds |dq| per joint. Adaptive damping: `singular_threshold` eps
    and `max_damping` l_max. `null_space_gain` k (0 disables the secondary task) and
    `limit_cost` H (see the module docstring).
    An attempt also stops after `stall_iterations` steps without progress (0.1 % less error).
    `restarts`: random restarts (uniform in the limits, drawn from `restart_seed`) tried only
    when the warm start does not converge and the target is not beyond the arm's reach. A
    restart may land on another arm configuration far from the seed, and an unreachable target
    inside the reach costs every restart: a teleoperation loop should bound `restarts` to its
    cycle budget and check the joint jump before commanding a result.
    """

    position_tolerance: float = 1e-3
    orientation_tolerance: float = math.radians(1.0)
    max_iterations: int = 60
    min_iterations: int = 1
    max_linear_step: float = 0.1
    max_angular_step: float = 0.5
    max_joint_step: float = 0.35
    singular_threshold: float = 0.02
    max_damping: float = 0.01
    null_space_gain: float = 0.1
    stall_iterations: int = 10
    limit_cost: Literal["barrier", "quadratic"] = "barrier"
    restarts: int = 6
    restart_seed: int = 0

    def __post_init__(self) -> None:
        positive = (
            "position_tolerance",
            "orientation_tolerance",
            "max_linear_step",
            "max_angular_step",
            "max_joint_step",
            "singular_threshold",
        )
        for name in positive:
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise KinematicsError(f"IKConfig.{name} {value!r} invalid (accepted: a number > 0)")
        for name in ("max_damping", "null_space_gain"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise KinematicsError(f"IKConfig.{name} {value!r} invalid (accepted: >= 0)")
        if not 1 <= self.max_iterations <= 10_000:
            raise KinematicsError(f"IKConfig.max_iterations {self.max_iterations!r} (1..10000)")
        if not 0 <= self.min_iterations <= self.max_iterations:
            raise KinematicsError(
                f"IKConfig.min_iterations {self.min_iterations!r} (0..max_iterations)"
            )
        if self.limit_cost not in ("barrier", "quadratic"):
            raise KinematicsError(
                f"IKConfig.limit_cost {self.limit_cost!r} invalid (accepted: barrier, quadratic)"
            )
        if not 1 <= self.stall_iterations:
            raise KinematicsError(f"IKConfig.stall_iterations {self.stall_iterations!r} (>= 1)")
        if not 0 <= self.restarts <= 100:
            raise KinematicsError(f"IKConfig.restarts {self.restarts!r} invalid (0..100)")


@dataclass(frozen=True)
class IKResult:
    """Outcome of one solve.

    `q`: joint angles (7,) rad, always inside the limits (the closest found when not
    reachable). `reachable`: converged within both tolerances. `position_error` m and
    `orientation_error` rad at `q`. `iterations`: steps taken over all attempts;
    An attempt also stops after `stall_iterations` steps without progress (0.1 % less error).
    `restarts`: random restarts used. `reason`: why not reachable ("" when reachable).
    """

    q: tuple[float, ...]
    reachable: bool
    position_error: float
    orientation_error: float
    iterations: int
    restarts: int = 0
    reason: str = ""


def rotation_log(rotation: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotation vector (3,) rad of a rotation matrix (axis * angle, angle in [0, pi])."""
    m = rotation
    vee = np.array([m[2, 1] - m[1, 2], m[0, 2] - m[2, 0], m[1, 0] - m[0, 1]])
    sin_angle = 0.5 * math.sqrt(vee @ vee)
    cos_angle = 0.5 * (m[0, 0] + m[1, 1] + m[2, 2] - 1.0)
    angle = math.atan2(sin_angle, cos_angle)
    if angle < 1e-7:
        return 0.5 * vee
    if angle < math.pi - 1e-3:
        return vee * (0.5 * angle / sin_angle)
    # Near pi the skew part vanishes: (R + R^T) / 2 = cos(angle) I + (1 - cos(angle)) a a^T.
    outer = (0.5 * (m + m.T) - cos_angle * np.eye(3)) / (1.0 - cos_angle)
    k = int(np.argmax(np.diag(outer)))
    axis = np.asarray(outer[:, k], dtype=np.float64) / math.sqrt(outer[k, k])
    if axis @ vee < 0.0:
        axis = -axis
    return axis * angle


def _finite_pose(pose: ArrayLike, what: str) -> NDArray[np.float64]:
    try:
        matrix = np.asarray(pose, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise KinematicsError(f"{what} must be a 4x4 numeric matrix") from e
    if matrix.shape != (4, 4):
        raise KinematicsError(f"{what} must be a 4x4 matrix, got shape {matrix.shape}")
    if not np.all(np.isfinite(matrix)):
        raise KinematicsError(f"{what} must be finite (no NaN or inf), got {matrix.tolist()}")
    rotation = matrix[:3, :3]
    if np.abs(rotation.T @ rotation - np.eye(3)).max() > 1e-6 or np.linalg.det(rotation) < 0:
        raise KinematicsError(f"{what} rotation is not orthonormal and right-handed")
    return matrix


class ArmIK:
    """Pose IK for the arm's tool frame (default: the hand's palm, tool0_T_palm()).

    `limits`: enforced on every returned q (rad). `tool_T`: tool0_T_tool (4x4). The solver
    keeps no state between calls: warm starts come from `q_seed`.
    """

    def __init__(
        self,
        limits: JointLimits = SDA5F_LIMITS,
        tool_T: ArrayLike = _PALM_TOOL,
        config: IKConfig | None = None,
        kinematics: ArmKinematics | None = None,
    ) -> None:
        self.config = config or IKConfig()
        self.kinematics = kinematics or ArmKinematics(ARM_LINKS, tool0_T_tool=tool_T)
        if limits.joint_count != self.kinematics.joint_count:
            raise KinematicsError(
                f"{limits.joint_count} joint limits for a {self.kinematics.joint_count}-joint arm"
            )
        self.limits = limits
        self._lower = np.array(limits.lower)
        self._upper = np.array(limits.upper)
        self._mid = 0.5 * (self._lower + self._upper)
        half = 0.5 * (self._upper - self._lower)
        self._inv_half = 1.0 / half
        # Upper bound on the tool origin's distance from joint 1's origin (fixed in the base).
        lengths = self.kinematics.reach_lengths
        zero = np.zeros(self.kinematics.joint_count)
        self._shoulder = self.kinematics.link_poses(zero)[0, :3, 3].copy()
        self.reach = float(lengths[1:].sum())
        """Greatest distance (m) of the tool origin from joint 1's origin (the shoulder)."""

    def forward(self, q: ArrayLike) -> Matrix4:
        """base_T_tool (4x4) at joint angles `q` (7,) rad."""
        return self.kinematics.base_T_tool(q)

    def solve(self, base_T_target: ArrayLike, q_seed: ArrayLike) -> IKResult:
        """Joint angles putting the tool frame at `base_T_target` (4x4), warm-started at q_seed.

        `q_seed` (7,) rad is clipped into the limits first. Raises KinematicsError (a
        ValueError) for a non-finite or malformed target or seed.
        """
        target = _finite_pose(base_T_target, "base_T_target")
        seed = np.asarray(q_seed, dtype=np.float64)
        if seed.shape != (self.kinematics.joint_count,):
            raise KinematicsError(
                f"q_seed must hold {self.kinematics.joint_count} joint angles (rad), "
                f"got shape {seed.shape}"
            )
        if not np.all(np.isfinite(seed)):
            raise KinematicsError(f"q_seed must be finite (no NaN or inf), got {seed.tolist()}")
        seed = np.clip(seed, self._lower, self._upper)
        config = self.config
        distance = float(np.linalg.norm(target[:3, 3] - self._shoulder))
        out_of_reach = distance > self.reach
        best = self._attempt(seed, target)
        iterations, restarts = best[3], 0
        if not best[4] and not out_of_reach and config.restarts:
            rng = np.random.default_rng(config.restart_seed)
            while restarts < config.restarts:
                restarts += 1
                attempt = self._attempt(rng.uniform(self._lower, self._upper), target)
                iterations += attempt[3]
                if attempt[4] or self._cost(attempt) < self._cost(best):
                    best = attempt
                if best[4]:
                    break
        q, position_error, orientation_error, _, converged = best
        reason = ""
        if not converged:
            if out_of_reach:
                reason = (
                    f"out of reach: target {distance:.3f} m from the shoulder joint, the arm "
                    f"reaches at most {self.reach:.3f} m"
                )
            else:
                reason = (
                    f"not converged after {iterations} iterations ({restarts} restarts): "
                    f"position error {position_error * 1e3:.1f} mm (tolerance "
                    f"{config.position_tolerance * 1e3:.1f} mm), orientation error "
                    f"{math.degrees(orientation_error):.2f} deg (tolerance "
                    f"{math.degrees(config.orientation_tolerance):.2f} deg)"
                )
        return IKResult(
            q=tuple(float(v) for v in q),
            reachable=converged,
            position_error=position_error,
            orientation_error=orientation_error,
            iterations=iterations,
            restarts=restarts,
            reason=reason,
        )

    @staticmethod
    def _cost(attempt: tuple[NDArray[np.float64], float, float, int, bool]) -> float:
        return attempt[1] + _RAD_TO_M * attempt[2]

    def _attempt(
        self, q: NDArray[np.float64], target: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], float, float, int, bool]:
        """(q, position error m, orientation error rad, iterations, converged) from q."""
        config = self.config
        target_p, target_r = target[:3, 3], target[:3, :3]
        error = np.empty(6)
        iteration = 0
        best_cost, since_best = math.inf, 0
        while True:
            p, r, jac = self.kinematics.tool_pose_and_jacobian(q)
            error[:3] = target_p - p
            error[3:] = rotation_log(target_r @ r.T)
            position_error = math.sqrt(error[:3] @ error[:3])
            orientation_error = math.sqrt(error[3:] @ error[3:])
            converged = (
                position_error <= config.position_tolerance
                and orientation_error <= config.orientation_tolerance
            )
            cost = position_error + _RAD_TO_M * orientation_error
            if cost < best_cost * (1.0 - _PROGRESS):
                best_cost, since_best = cost, 0
            else:
                since_best += 1
            if (
                (converged and iteration >= config.min_iterations)
                or iteration >= config.max_iterations
                or (since_best > config.stall_iterations and not converged)
            ):
                return q, position_error, orientation_error, iteration, converged
            if position_error > config.max_linear_step:
                error[:3] *= config.max_linear_step / position_error
            if orientation_error > config.max_angular_step:
                error[3:] *= config.max_angular_step / orientation_error
            q = self._step(q, jac, error)
            iteration += 1

    def _step(
        self, q: NDArray[np.float64], jac: NDArray[np.float64], error: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        dq = self._dls(q, jac, error)
        moved = q + dq
        if np.any((moved < self._lower) | (moved > self._upper)):
            blocked = ((q <= self._lower) & (dq < 0.0)) | ((q >= self._upper) & (dq > 0.0))
            if blocked.any():
                jac = jac.copy()
                jac[:, blocked] = 0.0
                dq = self._dls(q, jac, error, blocked)
                dq[blocked] = 0.0
        largest = float(np.abs(dq).max())
        if largest > self.config.max_joint_step:
            dq *= self.config.max_joint_step / largest
        stepped = np.minimum(np.maximum(q + dq, self._lower), self._upper)
        return np.asarray(stepped, dtype=np.float64)

    def _dls(
        self,
        q: NDArray[np.float64],
        jac: NDArray[np.float64],
        error: NDArray[np.float64],
        locked: NDArray[np.bool_] | None = None,
    ) -> NDArray[np.float64]:
        config = self.config
        u, s, vt = np.linalg.svd(jac, full_matrices=False)
        s_min = float(s[-1])
        eps = config.singular_threshold
        damping2 = 0.0 if s_min >= eps else (1.0 - (s_min / eps) ** 2) * config.max_damping**2
        s2 = s * s + 1e-12  # keeps s / (s^2 + l^2) finite when s = 0 and l = 0
        dq = vt.T @ (s / (s2 + damping2) * (u.T @ error))
        if config.null_space_gain > 0.0:
            x = (q - self._mid) * self._inv_half
            if config.limit_cost == "barrier":
                x2 = np.minimum(x * x, 0.99)
                grad = x / (1.0 - x2) ** 2 * self._inv_half
            else:
                grad = x * self._inv_half
            z = -config.null_space_gain * grad
            np.clip(z, -config.max_joint_step, config.max_joint_step, out=z)
            if locked is not None:
                z[locked] = 0.0
            dq += z - vt.T @ (vt @ z)  # exact null-space projector: J (I - V V^T) = 0
        return np.asarray(dq, dtype=np.float64)  # numpy's stubs leave svd's singular values Any


__all__ = ["ArmIK", "IKConfig", "IKResult", "rotation_log"]
