"""The grip a part needs and the grip the hand has, as figures a set reports when no grasp
holds (an estimate from statics, not a simulation).

Needed. To carry the part out, friction at the contacts must carry the force the hand applies
to it: its weight, the validation's resistance against the extraction direction d (r part
weights) and the peak force of its declared retention (R: a clip's break-out force, a sleeve's
friction; sim/retention.py), F = |m g (r d + z) + R d| (z up). Squeezed between two opposing
sides (the fingers against the palm or the thumb) with a normal force N, friction on both sides
gives at most 2 mu N, so N >= F / (2 mu) with mu the effective coefficient of the hand-part pair.

Available. A finger pressing at its tip with torque tau on its flexion joints pushes with
tau / L, L its length from the knuckle (the tendon hand's fingertip force, issue "Grasp truth");
with the palm taking the reaction the four fingers' forces add: N_max = sum_f tau / L_f. A grasp
that touches nearer the knuckles presses harder but holds the part less far into the hand; the
figure is the enveloping hand's, an upper bound for fingertip grasps.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from sim.hand_spec import FINGERS
from sim.validation_types import ValidationConfig

GRAVITY = 9.81  # m/s^2
_FOUR_FINGERS = ("index", "middle", "ring", "pinky")


def pair_friction(config: ValidationConfig) -> float:
    """The effective friction coefficient of the hand-part pair the validation simulates (the
    hand's links are 1.0, so the pair is the part's coefficient: Bullet multiplies them)."""
    return float(config.friction)


def flexion_torques(config: ValidationConfig) -> dict[str, float]:
    """Torque (N m) on each finger's flexion joints at the drives' rated pull, by finger (the
    smallest of its joints'; `parameters.flexion_torque_nm` of a set is the map by joint)."""
    by_joint = config.drive.flexion_torque_nm()
    return {finger.name: min(by_joint[j] for j in finger.flex_joint_names) for finger in FINGERS}


def grip_needed_n(
    mass_kg: float,
    extraction_direction: Sequence[float],
    resistance_weights: float,
    friction_pair: float,
    retention_n: float = 0.0,
) -> float:
    """The squeeze (N) two opposing sides need to carry the part out (module docstring)."""
    d = np.asarray(extraction_direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    weight = mass_kg * GRAVITY * (resistance_weights * d + np.array([0.0, 0.0, 1.0]))
    force = float(np.linalg.norm(weight + retention_n * d))
    return force / (2.0 * friction_pair)


def grip_available_n(torques: Mapping[str, float]) -> float:
    """The most the hand squeezes with (N): the four fingertip forces tau / L (module
    docstring)."""
    return sum(
        torques[f.name] / sum(p.length for p in f.phalanges)
        for f in FINGERS
        if f.name in _FOUR_FINGERS
    )


def grip_figures(
    config: ValidationConfig,
    mass_kg: float,
    extraction_direction: Sequence[float],
    retention_n: float = 0.0,
) -> tuple[float, float]:
    """(grip needed N, grip available N) of a part under validation `config`, held in its
    fixture with `retention_n` (N, its declared retention's peak force)."""
    needed = grip_needed_n(
        mass_kg,
        extraction_direction,
        config.resistance_weights,
        pair_friction(config),
        retention_n,
    )
    return needed, grip_available_n(flexion_torques(config))
