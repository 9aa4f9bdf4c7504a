"""Which palm pose each sample index draws: a quota per open face, hook samples for a part that
sits on a floor or posts, and local refinements of near misses.

Strata. Sample i belongs to stratum i mod S: the S - 1 (or S) faces of the sampling region (its
entries grouped by the part's box axes, sim/sampling_region.py) and, for a supported part, the
hooks. Every face the housing leaves open thus gets the same share of the samples whatever its
area: area-uniform sampling put 801 of C's 913 region entries, and with them nearly every
sample, on its top face.

Hooks. A part resting on a floor or on posts (a ray down from its underside meets the housing
within SUPPORT_GAP_M) is also sampled as a hand would hook it: the palm over its top face facing
down, its knuckle line just past the part's edge along the finger direction so the fingers come
down beside the part into the gap, and a deeper pre-curl (HOOK_PRESHAPE) so they start below
the palm; the thumb on the other side.

Neighbours. A grasp that held in the validation is tried again with its palm slid along the
palm x axis, across the fingers (NEIGHBOUR_SLIDES_M: 1.4 and 2.6 cm each way, so that a
neighbour is a distinct pose, 1 cm or more away), the rest of it unchanged: along a part that
the fingers wrap across, the same grasp a little further along holds as well, and the set gets
more grasps to choose from.

Refinements. A near miss (a trial that cages without opposing, or opposes without caging) is
tried again REFINE_PER_PARENT times with its palm slid, spun and tilted and its pre-shape and
thumb changed a little (REFINE_*) before it is dropped.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from sim.grasp_trial_types import GraspTrialResult
from sim.hand_spec import ACTUATORS, FINGERS, FLEX_PULSE_MAX, ActuatorSpec
from sim.physics_scene import GraspScene
from sim.sampling_region import (
    MAX_PRESHAPE,
    PalmSample,
    SamplingRegion,
    palm_rotation,
    sample_palm_pose,
)
from sim.transforms import se3, transform_points

SUPPORT_GAP_M = 0.04  # a floor or post this close under the part supports it
SUPPORT_SHARE = 0.05  # share of the underside's downward rays that must meet it
HOOK_PRESHAPE = (0.35, 0.75)  # finger pre-curl stroke range of a hook sample
HOOK_THUMB_PRESHAPE = (0.0, 0.5)
HOOK_EDGE_OFFSET_M = (-0.01, 0.025)  # knuckle line beyond the part's edge (m)
HOOK_LATERAL_M = 0.02  # slide of the palm along the edge (m, +-)
KNUCKLE_Y_M = max(f.base_xyz[1] for f in FINGERS)  # palm-frame y of the four fingers' bases
HOOK_NAME = "hook"
TILTS = 4  # oblique approaches per face, towards its in-plane box axes +-
APPROACHES_PER_FACE = 1 + TILTS
TILT_RAD = (np.radians(30.0), np.radians(50.0))  # how far an oblique approach is tilted

REFINE_OFFSET = 1_000_000  # sample indices of refinements start here
NEIGHBOUR_OFFSET = 2_000_000  # and those of the neighbours of grasps that held here
NEIGHBOUR_SLIDES_M = (-0.026, -0.014, 0.014, 0.026)  # along the palm x axis (across the fingers)
PROBE_OFFSET = 900_000  # and those of the probes that find the open strata here
PROBES_PER_STRATUM = 32  # a stratum none of whose probes clears the housing is closed
REFINE_PER_PARENT = 6
REFINE_SLIDE_M = 0.008
REFINE_NORMAL_M = 0.004
REFINE_SPIN_RAD = np.radians(15.0)
REFINE_TILT_RAD = np.radians(8.0)
REFINE_PRESHAPE = 0.15
REFINE_THUMB_PULSES = 200


@dataclass(frozen=True)
class HookSpec:
    """How to hook a supported part (object frame): `up` (3,) unit, away from its support;
    `top` m, the height of its highest point along `up`; `vertices` (M, 3) m of its hull."""

    up: NDArray[np.float64]
    top: float
    vertices: NDArray[np.float64]


@dataclass(frozen=True)
class SamplingPlan:
    """The region and, for a supported part, its hooks; sample i draws from stratum i mod
    `strata`: per face (in the region's group order) the straight approach and TILTS oblique
    ones (the palm normal tilted towards each in-plane box axis, +-), then the hooks. `axes`
    (3, 3): the part's box axes (columns, object frame) the faces were grouped along."""

    region: SamplingRegion
    hook: HookSpec | None = None
    axes: NDArray[np.float64] = field(default_factory=lambda: np.eye(3))
    # The strata the housing leaves open (probed, sim/generation_trials.py); None = all.
    open_strata: tuple[int, ...] | None = None

    @property
    def faces(self) -> int:
        return len(self.region.group_normals)

    @property
    def strata(self) -> int:
        """How many strata there are, open or not."""
        return max(1, self.faces * APPROACHES_PER_FACE + (self.hook is not None))

    @property
    def cycle(self) -> tuple[int, ...]:
        """The strata samples go round, in order."""
        return self.open_strata or tuple(range(self.strata))

    def stratum_of(self, index: int) -> int | None:
        """The stratum of sample `index`, None for a refinement."""
        if index >= REFINE_OFFSET:
            return None
        return self.cycle[index % len(self.cycle)]

    def tilt_direction(self, face: int, tilt: int) -> NDArray[np.float64]:
        """In-plane direction (3,) of oblique approach `tilt` (1..TILTS) of face `face`: the
        box axes other than the face's normal, + and -."""
        normal = self.region.group_normals[face]
        others = [a for a in self.axes.T if abs(float(a @ normal)) < 0.5]
        directions = [sign * a for a in others[:2] for sign in (1.0, -1.0)]
        return np.asarray(directions[(tilt - 1) % len(directions)], dtype=np.float64)

    def stratum_names(self) -> list[str]:
        """'face (+0.00, +0.00, +1.00)' for a straight approach of the face of that outward
        normal (object frame), '... tilted to (...)' for an oblique one, and 'hook'."""
        names = [] if self.faces else ["region"]
        for face, normal in enumerate(self.region.group_normals):
            name = "face (" + ", ".join(f"{v:+.2f}" for v in normal) + ")"
            names.append(name)
            for tilt in range(1, APPROACHES_PER_FACE):
                towards = self.tilt_direction(face, tilt)
                names.append(f"{name} tilted to (" + ", ".join(f"{v:+.2f}" for v in towards) + ")")
        return names + ([HOOK_NAME] if self.hook is not None else [])


def supported_hook(
    mesh_vertices: NDArray[np.float64],
    surface_points: NDArray[np.float64],
    surface_normals: NDArray[np.float64],
    world_T_object: NDArray[np.float64],
    scene: GraspScene,
) -> HookSpec | None:
    """The part's hook spec if it rests on something (a floor, posts, a shelf): rays from its
    downward-facing surface points (object frame, with outward normals) straight down (world
    -z) meet the housing or another part within SUPPORT_GAP_M for SUPPORT_SHARE of them."""
    down_object = world_T_object[:3, :3].T @ np.array([0.0, 0.0, -1.0])
    underside = surface_normals @ down_object > 0.7
    if not np.any(underside):
        return None
    starts_object = surface_points[underside] + 0.002 * down_object
    starts = transform_points(world_T_object, starts_object)
    ends = transform_points(world_T_object, starts_object + SUPPORT_GAP_M * down_object)
    if np.mean(scene.ray_hits(starts, ends)) < SUPPORT_SHARE:
        return None
    up = -down_object
    return HookSpec(up, float(np.max(mesh_vertices @ up)), np.asarray(mesh_vertices))


def hook_sample(
    hook: HookSpec, com_object: NDArray[np.float64], seed: int, index: int, palm_gap: float
) -> PalmSample:
    """A hook sample (its own RNG stream): palm facing down onto the top, spun uniformly, its
    knuckle line HOOK_EDGE_OFFSET_M beyond the part's extent along the finger direction."""
    rng = np.random.default_rng([seed, index, 0x4B])
    rotation = palm_rotation(hook.up, float(rng.uniform(0.0, 2.0 * np.pi)))
    fingers, across = rotation[:, 1], rotation[:, 0]
    com = np.asarray(com_object, dtype=np.float64)
    above_com = com + (hook.top - com @ hook.up) * hook.up
    edge = float(np.max((hook.vertices - com) @ fingers))
    knuckles = edge + rng.uniform(*HOOK_EDGE_OFFSET_M)
    center = (
        above_com
        + (knuckles - KNUCKLE_Y_M) * fingers
        + rng.uniform(-HOOK_LATERAL_M, HOOK_LATERAL_M) * across
        + palm_gap * hook.up
    )
    yaw, roll = ACTUATORS[5], ACTUATORS[6]
    return PalmSample(
        index,
        se3(rotation, center),
        int(rng.integers(yaw.pulse_min, yaw.pulse_max + 1)),
        int(rng.integers(roll.pulse_min, roll.pulse_max + 1)),
        float(rng.uniform(*HOOK_PRESHAPE)),
        float(rng.uniform(*HOOK_THUMB_PRESHAPE)),
    )


def draw_sample(
    plan: SamplingPlan, com_object: NDArray[np.float64], seed: int, index: int, palm_gap: float
) -> PalmSample:
    """Sample `index` of a run from its stratum (the open faces and approaches in turn, then
    the hooks)."""
    stratum = plan.stratum_of(index)
    assert stratum is not None, "a refinement's index"
    return draw_in_stratum(plan, stratum, com_object, seed, index, palm_gap)


def probe_index(stratum: int, k: int) -> int:
    """The sample index of probe `k` of `stratum` (their own streams)."""
    return PROBE_OFFSET + stratum * PROBES_PER_STRATUM + k


def draw_in_stratum(
    plan: SamplingPlan,
    stratum: int,
    com_object: NDArray[np.float64],
    seed: int,
    index: int,
    palm_gap: float,
) -> PalmSample:
    """Sample `index` drawn from `stratum`; an oblique approach's tilt is drawn in TILT_RAD
    from the sample's own stream."""
    if plan.hook is not None and stratum == plan.faces * APPROACHES_PER_FACE:
        return hook_sample(plan.hook, com_object, seed, index, palm_gap)
    if not plan.faces:
        return sample_palm_pose(plan.region, com_object, seed, index, palm_gap)
    face, approach = divmod(stratum, APPROACHES_PER_FACE)
    tilt = None
    if approach:
        angle = np.random.default_rng([seed, index, 0x54]).uniform(*TILT_RAD)
        tilt = (plan.tilt_direction(face, approach), float(angle))
    return sample_palm_pose(plan.region, com_object, seed, index, palm_gap, group=face, tilt=tilt)


def _axis_rotation(axis: NDArray[np.float64], angle: float) -> NDArray[np.float64]:
    k = axis / np.linalg.norm(axis)
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    rotation: NDArray[np.float64] = (
        np.eye(3) + np.sin(angle) * cross + (1.0 - np.cos(angle)) * cross @ cross
    )
    return rotation


def refined_index(parent: int, k: int) -> int:
    return REFINE_OFFSET + parent * REFINE_PER_PARENT + k


def refine_sample(parent: GraspTrialResult, seed: int, k: int) -> PalmSample:
    """Refinement `k` of a near miss (its own RNG stream): the parent's palm pose slid in the
    palm plane (+-REFINE_SLIDE_M) and towards the part (up to REFINE_NORMAL_M), spun about the
    palm normal (+-REFINE_SPIN_RAD) and tilted about the palm x and y axes (+-REFINE_TILT_RAD);
    its pre-shape strokes +-REFINE_PRESHAPE and thumb pulses +-REFINE_THUMB_PULSES."""
    rng = np.random.default_rng([seed, parent.index, k, 0x52])
    pose = np.asarray(parent.object_T_palm, dtype=np.float64)
    rotation = pose[:3, :3]
    turn = (
        _axis_rotation(rotation[:, 2], rng.uniform(-REFINE_SPIN_RAD, REFINE_SPIN_RAD))
        @ _axis_rotation(rotation[:, 0], rng.uniform(-REFINE_TILT_RAD, REFINE_TILT_RAD))
        @ _axis_rotation(rotation[:, 1], rng.uniform(-REFINE_TILT_RAD, REFINE_TILT_RAD))
    )
    slide = rng.uniform(-REFINE_SLIDE_M, REFINE_SLIDE_M, 2)
    position = (
        pose[:3, 3] + rotation[:, :2] @ slide + rng.uniform(0.0, REFINE_NORMAL_M) * rotation[:, 2]
    )
    pulses = parent.preshape_actuation
    yaw, roll = ACTUATORS[5], ACTUATORS[6]

    def stroke(pulse: int) -> float:
        value = pulse / FLEX_PULSE_MAX + rng.uniform(-REFINE_PRESHAPE, REFINE_PRESHAPE)
        return float(np.clip(value, 0.0, max(MAX_PRESHAPE, HOOK_PRESHAPE[1])))

    def thumb(pulse: int, actuator: ActuatorSpec) -> int:
        shifted = pulse + int(rng.integers(-REFINE_THUMB_PULSES, REFINE_THUMB_PULSES + 1))
        return int(np.clip(shifted, actuator.pulse_min, actuator.pulse_max))

    finger_preshape = stroke(int(np.mean(pulses[1:5])))
    thumb_preshape = stroke(pulses[0])
    return PalmSample(
        refined_index(parent.index, k),
        se3(turn @ rotation, position),
        thumb(pulses[5], yaw),
        thumb(pulses[6], roll),
        finger_preshape,
        thumb_preshape,
    )


def neighbour_index(parent: int, k: int) -> int:
    return NEIGHBOUR_OFFSET + parent * len(NEIGHBOUR_SLIDES_M) + k


def neighbour_sample(parent: GraspTrialResult, k: int) -> PalmSample:
    """Neighbour `k` of a grasp that held: its palm slid by NEIGHBOUR_SLIDES_M[k] along the
    palm x axis, the same spin, tilt, pre-shape and thumb."""
    pose = np.array(parent.object_T_palm, dtype=np.float64, copy=True)
    pose[:3, 3] += NEIGHBOUR_SLIDES_M[k] * pose[:3, 0]
    pulses = parent.preshape_actuation
    return PalmSample(
        neighbour_index(parent.index, k),
        pose,
        pulses[5],
        pulses[6],
        float(np.mean(pulses[1:5])) / FLEX_PULSE_MAX,
        pulses[0] / FLEX_PULSE_MAX,
    )
