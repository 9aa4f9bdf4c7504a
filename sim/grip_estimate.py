"""The grip a part needs and the grip the hand has, as figures a set reports when no grasp
holds (an estimate from statics, not a simulation).

Needed. To carry the part out, friction at the contacts must carry the force the hand applies
to it: its weight and the declared resistance against the extraction direction d,
F = m g |r d + z| (r in part weights, z up). Squeezed between two opposing sides (the fingers
against the palm or the thumb) with a normal force N, friction on both sides gives at most
2 mu N, so N >= F / (2 mu) with mu the effective coefficient of the hand-part pair.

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

GRAVITY = 9.81  # m/s^2
_FOUR_FINGERS = ("index", "middle", "ring", "pinky")


def pair_friction(config: object) -> float:
    """The effective friction coefficient of the hand-part pair of a validation config: its
    `friction_pair` if it declares one, else its `friction` squared (Bullet multiplies the
    two bodies' coefficients, FACTS.md)."""
    pair = getattr(config, "friction_pair", None)
    if isinstance(pair, (int, float)):
        return float(pair)
    return float(getattr(config, "friction", 0.5)) ** 2


def flexion_torques(config: object) -> dict[str, float]:
    """Torque (N m) on each finger's flexion joints at the rated grip: the config's
    `flexion_torque_nm` (a number or a map by joint or finger name) if it has one, else its
    position motors' `joint_effort_limit_nm`."""
    rated = getattr(config, "flexion_torque_nm", None)
    if rated is None:
        rated = float(getattr(config, "joint_effort_limit_nm", 0.0))
    torques = {}
    for finger in FINGERS:
        if isinstance(rated, Mapping):
            values = [rated[j] for j in finger.flex_joint_names if j in rated]
            value = min(values) if values else rated.get(finger.name, 0.0)
        else:
            value = rated
        torques[finger.name] = float(value)
    return torques


def grip_needed_n(
    mass_kg: float,
    extraction_direction: Sequence[float],
    resistance_weights: float,
    friction_pair: float,
) -> float:
    """The squeeze (N) two opposing sides need to carry the part out (module docstring)."""
    d = np.asarray(extraction_direction, dtype=np.float64)
    d = d / np.linalg.norm(d)
    force = mass_kg * GRAVITY * float(np.linalg.norm(resistance_weights * d + [0.0, 0.0, 1.0]))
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
    config: object, mass_kg: float, extraction_direction: Sequence[float]
) -> tuple[float, float]:
    """(grip needed N, grip available N) of a part under validation `config`."""
    needed = grip_needed_n(
        mass_kg,
        extraction_direction,
        float(getattr(config, "resistance_weights", 1.0)),
        pair_friction(config),
    )
    return needed, grip_available_n(flexion_torques(config))
