"""One grasp trial (section III-B): palm on the surface, fingers closed to contact, evaluation."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from sim.approach import approach_is_clear
from sim.finger_coupling import Joints, advance, free_flexion, max_budget_for_travel, stroke_of
from sim.grasp_opposition import contact_normal
from sim.grasp_quality import cages, hull_com_distance, is_degenerate
from sim.grasp_trial_types import (
    REJECT_APPROACH,
    REJECT_HOUSING,
    REJECT_OBJECT,
    REJECT_SELF,
    REJECTION_REASONS,
    GraspTrialResult,
    TrialConfig,
)
from sim.hand_spec import (
    ACTUATORS,
    ALL_LINK_NAMES,
    FINGERS,
    FLEX_PULSE_MAX,
    FingerSpec,
    pulse_to_joint,
)
from sim.physics_scene import GraspScene
from sim.sampling_region import PalmSample
from sim.transforms import invert, transform_points


@dataclass
class _FingerState:
    q: Joints = (0.0, 0.0, 0.0)
    locked_through: int = -1
    stalled: bool = False


@dataclass(frozen=True)
class _Step:
    """One closing step of a finger: where it started, the stroke it was given, its locks then."""

    q_before: Joints
    budget: float
    locked_before: int


def _reach(finger: FingerSpec) -> Joints:
    """Distance (m) from each flexion joint to the farthest point of the finger (conservative)."""
    lengths = [p.length for p in finger.phalanges]
    thickness = max(p.thickness for p in finger.phalanges)
    return tuple(math.hypot(sum(lengths[j:]), thickness) for j in range(3))  # type: ignore[return-value]


_REACH = {f.name: _reach(f) for f in FINGERS}
_LIMITS = {f.name: f.flex_limits for f in FINGERS}


def precheck(scene: GraspScene, config: TrialConfig) -> str | None:
    """Reason the open hand at its current pose starts in collision, or None if it is free."""
    contacts = scene.overlaps(0.0)
    environment = set(scene.environment_ids)
    if any(body in environment for _, body, _ in contacts):
        return REJECT_HOUSING
    for _, body, distance in contacts:
        if body == scene.hand_id:
            return REJECT_SELF
        if body == scene.object_id and distance < -config.precheck_object_tolerance:
            return REJECT_OBJECT
    return None


def approach_until_free(
    scene: GraspScene, world_T_palm: NDArray[np.float64], config: TrialConfig
) -> NDArray[np.float64]:
    """Back the open hand off along the palm normal until it no longer overlaps the object.

    The hand is thus placed as if it approached the sampled point along the surface normal and
    stopped at first contact (the palm on a flat face, or the fingers on a protrusion under them).
    Returns the pose used (unchanged when the sampled pose is already free).
    """

    def overlaps_object(offset: float) -> bool:
        pose = world_T_palm.copy()
        pose[:3, 3] -= offset * world_T_palm[:3, 2]
        scene.set_palm_pose(pose)
        return scene.object_overlap() > config.precheck_object_tolerance

    if not overlaps_object(0.0):
        return world_T_palm
    low, high = 0.0, config.max_approach_backoff
    if overlaps_object(high):
        return world_T_palm  # left overlapping: the pre-check rejects it
    for _ in range(config.bisection_steps + 2):
        middle = (low + high) / 2.0
        if overlaps_object(middle):
            low = middle
        else:
            high = middle
    pose = world_T_palm.copy()
    pose[:3, 3] -= high * world_T_palm[:3, 2]
    scene.set_palm_pose(pose)
    return pose


def _colliding_links(scene: GraspScene, links: list[int], tolerance: float) -> set[int]:
    wanted = set(links)
    return {link for link, _, _ in scene.overlaps(tolerance, wanted) if link in wanted}


def close_fingers(
    scene: GraspScene, config: TrialConfig, preshape: dict[str, Joints] | None = None
) -> dict[str, _FingerState]:
    """Close all five fingers at once, each independently until its phalanges stall on contact.

    Each step adds to every moving finger the largest tendon stroke that keeps its travel under
    `max_step_travel`; a finger whose links then overlap anything is bisected back to the contact
    and the joints proximal to (and of) its most distal touching phalanx lock (finger_coupling.py).
    """
    states = {f.name: _FingerState((preshape or {}).get(f.name, (0.0, 0.0, 0.0))) for f in FINGERS}
    while True:
        moving: dict[str, _Step] = {}
        joint_indices: list[int] = []
        joint_values: list[float] = []
        for name, state in states.items():
            if state.stalled:
                continue
            limits = _LIMITS[name]
            budget = min(
                max_budget_for_travel(
                    state.q, state.locked_through, limits, _REACH[name], config.max_step_travel
                ),
                sum(limits) - sum(state.q),
            )
            new_q = (
                advance(state.q, state.locked_through, limits, budget) if budget > 1e-9 else state.q
            )
            if max(abs(a - b) for a, b in zip(new_q, state.q, strict=False)) < 1e-9:
                state.stalled = True
                continue
            moving[name] = _Step(state.q, budget, state.locked_through)
            joint_indices += scene.finger_joint_indices[name]
            joint_values += new_q
            state.q = new_q
        if not moving:
            return states
        scene.set_joints(joint_indices, joint_values)
        moved_links = [link for n in moving for link in scene.finger_link_indices[n]]
        # A finger bisected back can end where another finger has just moved: re-check until the
        # step leaves no overlap (at worst every finger returns to its collision-free start).
        for _ in range(len(moving) + 1):
            colliding = _colliding_links(scene, moved_links, config.penetration_tolerance)
            retracted = False
            for name, step in moving.items():
                hit = _moved_links_hit(scene, states[name], name, colliding, step)
                if hit:
                    _bisect_to_contact(scene, states[name], name, step, max(hit), config)
                    retracted = True
            if not retracted:
                break


def _moved_links_hit(
    scene: GraspScene, state: _FingerState, name: str, colliding: set[int], step: _Step
) -> list[int]:
    """Phalanx indices of the finger that moved in this step and collide. Links locked before the
    step did not move, so an overlap another finger pushed into them does not stop this one; a
    finger already back at its start of step has nothing left to retract."""
    if state.q == step.q_before:
        return []
    links = scene.finger_link_indices[name]
    return [i for i, link in enumerate(links) if link in colliding and i > step.locked_before]


def _bisect_to_contact(
    scene: GraspScene,
    state: _FingerState,
    name: str,
    step: _Step,
    deepest_hit: int,
    config: TrialConfig,
) -> None:
    """Back the finger's step off to the last collision-free fraction (bisection) and lock the
    joints up to its most distal touching phalanx. Can be repeated within a step: it always
    restarts from the step's start and its locks."""
    limits = _LIMITS[name]
    links, joints = scene.finger_link_indices[name], scene.finger_joint_indices[name]
    low, high = 0.0, 1.0
    for _ in range(config.bisection_steps):
        middle = (low + high) / 2.0
        state.q = advance(step.q_before, step.locked_before, limits, middle * step.budget)
        scene.set_joints(joints, state.q)
        colliding = _colliding_links(scene, links, config.penetration_tolerance)
        hit = _moved_links_hit(scene, state, name, colliding, step)
        if hit:
            high = middle
            deepest_hit = max(hit)
        else:
            low = middle
    state.q = advance(step.q_before, step.locked_before, limits, low * step.budget)
    scene.set_joints(joints, state.q)
    state.locked_through = max(step.locked_before, deepest_hit)
    state.stalled = state.locked_through >= 2


class _Evaluation(NamedTuple):
    contact: tuple[str, ...]
    surrounding: tuple[str, ...]
    points: NDArray[np.float64]
    caging: bool
    d_h: float
    penetration: float
    normals: NDArray[np.float64]


def evaluate(
    scene: GraspScene,
    world_T_object: NDArray[np.float64],
    com_object: NDArray[np.float64],
    config: TrialConfig,
) -> _Evaluation:
    """Contact and surrounding links, points P (object frame), caging (eq. 1), d_h (eq. 2),
    penetration, and the part's outward normal at each contact (object frame)."""
    contact, surrounding, links, normals = [], [], [], []
    object_R_world = world_T_object[:3, :3].T
    for name in ALL_LINK_NAMES:
        link = scene.link_index[name]
        distance = scene.link_distance(link, scene.object_id, config.surround_distance)
        if distance <= config.contact_distance:
            contact.append(name)
            links.append(link)
            normal = contact_normal(scene, link, config.surround_distance)
            normals.append(object_R_world @ normal if normal is not None else np.zeros(3))
        elif distance <= config.surround_distance:
            surrounding.append(name)
            links.append(link)
    points = (
        transform_points(invert(world_T_object), scene.link_centers_world(links))
        if links
        else np.zeros((0, 3))
    )
    caging = cages(points, com_object)
    d_h = hull_com_distance(points, com_object) if not is_degenerate(points) else float("nan")
    overlaps = [-d for _, _, d in scene.overlaps(0.0)]
    return _Evaluation(
        tuple(contact),
        tuple(surrounding),
        points,
        caging,
        d_h,
        max(overlaps, default=0.0),
        np.asarray(normals, dtype=np.float64).reshape(-1, 3),
    )


def place_hand(
    scene: GraspScene,
    world_T_object: NDArray[np.float64],
    sample: PalmSample,
    config: TrialConfig,
) -> tuple[NDArray[np.float64], dict[str, Joints]] | str:
    """Put the pre-shaped open hand of `sample` on the part (backed off until free) and check
    it: the palm pose used and the pre-shape (rad per finger), or the rejection reason."""
    yaw_actuator, roll_actuator = ACTUATORS[5], ACTUATORS[6]
    world_T_palm = world_T_object @ sample.object_T_palm
    scene.set_palm_pose(world_T_palm)
    scene.open_hand(
        pulse_to_joint(yaw_actuator, sample.thumb_yaw_pulse),
        pulse_to_joint(roll_actuator, sample.thumb_roll_pulse),
    )
    preshape = {
        f.name: free_flexion(
            sample.thumb_preshape if f.name == "thumb" else sample.finger_preshape, _LIMITS[f.name]
        )
        for f in FINGERS
    }
    for name, q in preshape.items():
        scene.set_joints(scene.finger_joint_indices[name], q)
    world_T_palm = approach_until_free(scene, world_T_palm, config)
    rejection = precheck(scene, config)
    if rejection is not None:
        return rejection
    if not approach_is_clear(scene, world_T_palm, config.approach):
        return REJECT_APPROACH
    return world_T_palm, preshape


def run_trial(
    scene: GraspScene,
    world_T_object: NDArray[np.float64],
    com_object: NDArray[np.float64],
    sample: PalmSample,
    config: TrialConfig,
) -> GraspTrialResult | str:
    """Run one trial; returns the result, or the pre-check rejection reason (REJECTION_REASONS)."""
    placed = place_hand(scene, world_T_object, sample, config)
    if isinstance(placed, str):
        return placed
    world_T_palm, preshape = placed
    states = close_fingers(scene, config, preshape)
    contact, surrounding, points, caging, d_h, penetration, normals = evaluate(
        scene, world_T_object, com_object, config
    )
    flex_pulses = tuple(
        int(round(FLEX_PULSE_MAX * stroke_of(states[f.name].q, _LIMITS[f.name]))) for f in FINGERS
    )
    preshape_pulses = tuple(
        int(round(FLEX_PULSE_MAX * stroke_of(preshape[f.name], _LIMITS[f.name]))) for f in FINGERS
    )
    thumb_pulses = (sample.thumb_yaw_pulse, sample.thumb_roll_pulse)
    return GraspTrialResult(
        index=sample.index,
        object_T_palm=invert(world_T_object) @ world_T_palm,
        actuation=flex_pulses + thumb_pulses,
        joint_positions=scene.joint_positions(),
        preshape_actuation=preshape_pulses + thumb_pulses,
        fingers_without_contact=tuple(
            f.name for f in FINGERS if not any(link in contact for link in f.link_names)
        ),
        contact_links=contact,
        surrounding_links=surrounding,
        points=points,
        caging=caging,
        d_h=d_h,
        max_penetration=penetration,
        contact_normals=normals,
    )


__all__ = [
    "REJECTION_REASONS",
    "REJECT_APPROACH",
    "REJECT_HOUSING",
    "REJECT_OBJECT",
    "REJECT_SELF",
    "GraspTrialResult",
    "TrialConfig",
    "evaluate",
    "place_hand",
    "run_trial",
]
