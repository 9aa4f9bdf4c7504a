"""What an offered AT carries beyond its verdict: the extraction margin (bisection on an extra
resistance) and the perturbed runs (how often a grasp that extracted still does when the hand is
placed, the joints set, the friction, the part's mass and the grip are a little off)."""

from __future__ import annotations

import hashlib
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from sim.hand_spec import ALL_JOINT_NAMES, FINGERS
from sim.transforms import se3

if TYPE_CHECKING:
    from sim.grasp_validation import Settled, ValidationScene

_UPPER = {
    j: limit for f in FINGERS for j, limit in zip(f.flex_joint_names, f.flex_limits, strict=True)
}


def _rotation(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    rotation: NDArray[np.float64] = np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)
    return rotation


def grasp_seed(seed: int, world_T_palm: NDArray[np.float64], contact_q: NDArray[np.float64]) -> int:
    """A seed of the grasp itself (its pose and posture) and the protocol's seed: the runs do
    not depend on which worker validates it, or in what order."""
    digest = hashlib.sha256(np.round(np.asarray(world_T_palm), 9).tobytes())
    digest.update(np.round(np.asarray(contact_q), 9).tobytes())
    digest.update(int(seed).to_bytes(8, "little", signed=True))
    return int.from_bytes(digest.digest()[:8], "little")


def perturbed_runs(
    scene: ValidationScene,
    world_T_palm: NDArray[np.float64],
    contact_q: NDArray[np.float64],
    target_q: NDArray[np.float64],
) -> float:
    """The share of `robustness_runs` perturbed squeezes and (short) extractions against the
    retention plus `resistance_weights` weights that succeed. Each run draws: the palm moved
    uniformly up to `perturb_palm_m` per axis and turned up to `perturb_palm_rad` about a random
    axis; every joint of the contact and commanded postures moved by the same draw up to
    `perturb_joint_rad` (within its range); friction and mass scaled by 1 +- `perturb_friction`
    / `perturb_mass`; the grip drawn in `perturb_grip`."""
    c = scene.config
    rng = np.random.default_rng(grasp_seed(c.robustness_seed, world_T_palm, contact_q))
    lower = np.zeros(len(ALL_JOINT_NAMES))
    upper = np.array([_UPPER.get(j, np.inf) for j in ALL_JOINT_NAMES])
    passed = 0
    for _ in range(c.robustness_runs):
        offset = rng.uniform(-c.perturb_palm_m, c.perturb_palm_m, 3)
        axis = rng.normal(size=3)
        axis /= np.linalg.norm(axis)
        angle = rng.uniform(-c.perturb_palm_rad, c.perturb_palm_rad)
        pose = world_T_palm @ se3(_rotation(axis, angle), np.zeros(3))
        pose[:3, 3] += offset
        dq = rng.uniform(-c.perturb_joint_rad, c.perturb_joint_rad, len(ALL_JOINT_NAMES))
        friction = 1.0 + rng.uniform(-c.perturb_friction, c.perturb_friction)
        mass = 1.0 + rng.uniform(-c.perturb_mass, c.perturb_mass)
        grip = rng.uniform(*c.perturb_grip)
        contact = np.clip(np.asarray(contact_q) + dq, lower, upper)
        target = np.clip(np.asarray(target_q) + dq, lower, upper)
        settled = scene.squeeze(pose, contact, target, grip, mass, friction, c.short_squeeze_s)
        if not scene.settled_in_place(settled):
            continue
        weight = scene.mass * 9.81
        pulled = scene.short_pull(pose, settled, c.resistance_weights * weight)
        passed += int(pulled.extracted)
    return passed / c.robustness_runs if c.robustness_runs else 0.0


def extraction_margin(
    scene: ValidationScene,
    world_T_palm: NDArray[np.float64],
    settled: Settled,
    squeezed: tuple[int, tuple[bool, float]],
) -> float:
    """The largest extra resistance (N) a grasp that extracted against `resistance_weights`
    weights still extracts against: bisection between that and `margin_max_weights` weights,
    each trial a short pull from the squeezed state `squeezed` (PyBullet state id, retention
    state)."""
    c, p = scene.config, scene._p

    def extracts(force: float) -> bool:
        p.restoreState(stateId=squeezed[0], physicsClientId=scene.client)
        scene.hand.disable_motors()
        scene.retention_active, scene.retention_state = True, squeezed[1]
        return scene.short_pull(world_T_palm, settled, force).extracted

    low, high = c.resistance_weights * scene.weight_n, c.margin_max_weights * scene.weight_n
    if extracts(high):
        return high
    for _ in range(c.margin_bisections):
        middle = 0.5 * (low + high)
        if extracts(middle):
            low = middle
        else:
            high = middle
    return low
