"""The valid sampling region for the palm on a component's exposed surface; palm pose samples."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import trimesh
from numpy.typing import NDArray

from sim.component_mesh import outward_face_normals
from sim.hand_spec import ACTUATORS
from sim.physics_scene import GraspScene
from sim.transforms import se3, transform_points


@dataclass(frozen=True)
class SamplingRegion:
    """Valid palm placements on the exposed surface (object frame).

    Entry k is a surface point `points[k]` (m) with outward unit normal `normals[k]` and a palm spin
    sector `spins[k]` (rad, centre of a sector of width `spin_width`) in which the open hand clears
    the housing and other parts. `cumulative` (K,) is the cumulative sampling weight (ends at 1);
    `candidates` is how many surface points were tested, `free_points` how many had clearance.
    `groups` (K,) is the face of each entry (an index into `group_normals` (G, 3), the outward
    directions of the part's faces the housing leaves open, object frame): every face gets its
    quota of samples (sim/sampling_plan.py).
    """

    points: NDArray[np.float64]
    normals: NDArray[np.float64]
    spins: NDArray[np.float64]
    spin_width: float
    cumulative: NDArray[np.float64]
    candidates: int
    free_points: int
    groups: NDArray[np.int64] = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    group_normals: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 3)))

    def __len__(self) -> int:
        return len(self.points)


@dataclass(frozen=True)
class PalmSample:
    """Sample `index`: palm pose `object_T_palm` (4x4, object frame) and the aperture: thumb yaw
    and roll pulses, and the pre-shape (initial flexion stroke) the fingers close from."""

    index: int
    object_T_palm: NDArray[np.float64]
    thumb_yaw_pulse: int
    thumb_roll_pulse: int
    finger_preshape: float = 0.0  # initial stroke in [0, 1] of the four fingers
    thumb_preshape: float = 0.0  # initial stroke in [0, 1] of the thumb flexion


@dataclass(frozen=True)
class RegionConfig:
    """How the region is built (lengths in m).

    - `candidates`: surface points drawn (area-uniform) before filtering.
    - `clearance`: free length needed along the outward normal (the back of the hand is 26 mm
      thick): a ray from the point that hits the housing, another part or the object itself
      within it makes the point invalid.
    - `spin_sectors`: palm spins about the normal tested per point, with the open hand (thumb at
      mid yaw) against the housing and the other parts; only collision-free sectors are kept.
    - `palm_gap`: offset of the palmar face from the surface point.
    """

    candidates: int = 1024
    clearance: float = 0.05
    spin_sectors: int = 12
    palm_gap: float = 0.0001


def palm_rotations(normals: NDArray[np.float64], spins: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rotations (K, 3, 3) with z axis -normal (palm facing the surface), spun about it (rad)."""
    z = -normals / np.linalg.norm(normals, axis=1, keepdims=True)
    helper = np.eye(3)[np.argmin(np.abs(z), axis=1)]
    x = np.cross(helper, z)
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    y = np.cross(z, x)
    c, s = np.cos(spins)[:, None], np.sin(spins)[:, None]
    return np.stack([c * x + s * y, -s * x + c * y, z], axis=2)


def palm_rotation(normal: NDArray[np.float64], spin: float) -> NDArray[np.float64]:
    """Rotation whose z axis is -normal (palm facing the surface), spun by `spin` rad about it."""
    rotation: NDArray[np.float64] = palm_rotations(
        np.asarray(normal, dtype=np.float64)[None], np.array([spin])
    )[0]
    return rotation


def candidate_points(
    mesh: trimesh.Trimesh,
    com_object: NDArray[np.float64],
    world_T_object: NDArray[np.float64],
    scene: GraspScene,
    seed: int,
    config: RegionConfig,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Area-uniform surface points (object frame) and outward normals with `clearance` free."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5A4D]))
    points, faces = trimesh.sample.sample_surface(mesh, config.candidates, seed=rng)
    normals = outward_face_normals(mesh, com_object)[faces]
    starts = transform_points(world_T_object, points + 0.002 * normals)
    ends = transform_points(world_T_object, points + config.clearance * normals)
    free = ~scene.ray_hits(starts, ends)
    return points[free], normals[free]


def free_sectors(
    scene: GraspScene,
    world_T_object: NDArray[np.float64],
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    config: RegionConfig,
) -> list[tuple[int, float]]:
    """(point index, sector-centre spin) pairs where the open hand and the wrist behind it clear
    the environment."""
    spin_width = 2.0 * np.pi / config.spin_sectors
    yaw = ACTUATORS[5]
    scene.open_hand(thumb_yaw=0.5 * (yaw.joint_min + yaw.joint_max), thumb_roll=0.0)
    free = []
    for k, (point, normal) in enumerate(zip(points, normals, strict=False)):
        for sector in range(config.spin_sectors):
            spin = (sector + 0.5) * spin_width
            object_T_palm = se3(palm_rotation(normal, spin), point + config.palm_gap * normal)
            world_T_palm = world_T_object @ object_T_palm
            scene.set_palm_pose(world_T_palm)
            scene.set_wrist_pose(world_T_palm)
            if not scene.touches_environment() and not scene.wrist_touches_environment():
                free.append((k, spin))
    scene.set_wrist_pose(None)
    return free


def face_groups(
    normals: NDArray[np.float64], axes: NDArray[np.float64]
) -> tuple[NDArray[np.int64], NDArray[np.float64]]:
    """The face of each outward normal (K, 3): the nearest of the six directions +-axes[:, i]
    (`axes` (3, 3), columns the part's box axes, object frame). Returns (labels (K,) into the
    directions present, those directions (G, 3)), faces in the order +a0, -a0, +a1, ..."""
    directions = np.concatenate([axes.T[:, None, :], -axes.T[:, None, :]], axis=1).reshape(6, 3)
    if len(normals) == 0:
        return np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    nearest = np.argmax(np.asarray(normals) @ directions.T, axis=1)
    present = np.unique(nearest)
    relabel = np.full(6, -1, dtype=np.int64)
    relabel[present] = np.arange(len(present))
    return relabel[nearest], directions[present]


def assemble_region(
    points: NDArray[np.float64],
    normals: NDArray[np.float64],
    sectors: list[tuple[int, float]],
    config: RegionConfig,
    axes: NDArray[np.float64] | None = None,
) -> SamplingRegion:
    """The region from the free (point, spin) pairs. Each free point weighs the same, shared
    among its free spins: the palm positions stay area-uniform over the free surface however
    many spins each point allows (a small end face where every spin is free would otherwise
    outweigh a large side face that only a few spins fit). Entries are grouped by face along
    `axes` (3, 3) (columns; None = the object frame's axes)."""
    index = np.array([k for k, _ in sectors], dtype=np.int64)
    if len(index):
        weights = np.cumsum(1.0 / np.bincount(index)[index])
        cumulative = weights / weights[-1]
    else:
        cumulative = np.zeros(0)
    entry_normals = normals[index].reshape(-1, 3)
    groups, group_normals = face_groups(entry_normals, np.eye(3) if axes is None else axes)
    return SamplingRegion(
        points[index].reshape(-1, 3),
        entry_normals,
        np.array([s for _, s in sectors]),
        2.0 * np.pi / config.spin_sectors,
        cumulative,
        config.candidates,
        len(points),
        groups,
        group_normals,
    )


def build_sampling_region(
    mesh: trimesh.Trimesh,
    com_object: NDArray[np.float64],
    world_T_object: NDArray[np.float64],
    scene: GraspScene,
    seed: int,
    config: RegionConfig = RegionConfig(),
) -> SamplingRegion:
    """Surface points with normal clearance, times the spin sectors where the open hand is free."""
    points, normals = candidate_points(mesh, com_object, world_T_object, scene, seed, config)
    return assemble_region(
        points, normals, free_sectors(scene, world_T_object, points, normals, config), config
    )


# Where the COM should project in the palm frame (x, y in m) for the fingers (curling down beyond
# y = +47.5 mm) and the opposed thumb (coming down near x = +30 mm, y = -36 mm) to wrap around it.
# Measured on 1500 trials each of the shipped A and B (seed 0): opposing caging trials came
# 5-20 times as often with the COM at x in [-20, 10] mm, y in [20, 50] mm as elsewhere, where
# (15, 30) mm with a 20 mm spread had put most samples.
WRAP_TARGET_XY = (-0.005, 0.032)
WRAP_SIGMA = 0.01
WRAP_CANDIDATES = 64
# Pre-shapes (initial strokes) are drawn in [0, MAX_PRESHAPE]: a partly curled hand fits where an
# open one would hit the housing.
MAX_PRESHAPE = 0.4
# The palm centre slides up to this far (m) in the palm plane from its region point, so positions
# vary continuously rather than only over the region's discrete points.
POSITION_JITTER = 0.015


def tilted_normals(
    normals: NDArray[np.float64], direction: NDArray[np.float64], angle: float
) -> NDArray[np.float64]:
    """Unit normals (K, 3) tilted by `angle` rad towards `direction` (3,) (its part
    orthogonal to each normal; a normal parallel to it is left as it is)."""
    along = normals @ direction
    side = direction[None, :] - along[:, None] * normals
    length = np.linalg.norm(side, axis=1, keepdims=True)
    side = np.where(length > 1e-9, side / np.maximum(length, 1e-12), 0.0)
    tilted = np.cos(angle) * normals + np.sin(angle) * side
    tilted[length[:, 0] <= 1e-9] = normals[length[:, 0] <= 1e-9]
    unit: NDArray[np.float64] = tilted / np.linalg.norm(tilted, axis=1, keepdims=True)
    return unit


def _draw_entries(
    region: SamplingRegion, rng: np.random.Generator, count: int, group: int | None
) -> NDArray[np.int64]:
    """`count` region entries drawn by their weights, among those of face `group` (None: all)."""
    if group is None:
        return np.minimum(
            np.searchsorted(region.cumulative, rng.random(count), side="right"), len(region) - 1
        )
    members = np.flatnonzero(region.groups == group)
    weights = np.diff(np.concatenate([[0.0], region.cumulative]))[members]
    cumulative = np.cumsum(weights) / weights.sum()
    picks = np.searchsorted(cumulative, rng.random(count), side="right")
    return members[np.minimum(picks, len(members) - 1)]


def sample_palm_pose(
    region: SamplingRegion,
    com_object: NDArray[np.float64],
    seed: int,
    index: int,
    palm_gap: float,
    wrap_bias: float = 0.85,
    group: int | None = None,
    tilt: tuple[NDArray[np.float64], float] | None = None,
) -> PalmSample:
    """Sample `index` of a run: its own RNG stream, so results do not depend on the worker count.

    Picks a region entry (of face `group` only, unless None), a spin inside its sector and a
    slide of the palm centre in the palm plane (POSITION_JITTER); with `tilt` (a unit direction
    (3,) object frame and an angle in rad) the palm normal is tilted from the surface normal by
    that angle towards that direction (an oblique approach). With probability `wrap_bias`
    the best of WRAP_CANDIDATES draws weighted by how close the COM projects to WRAP_TARGET_XY
    in the palm frame (sampling biased towards wrapping), otherwise one uniform draw; then the
    thumb's yaw and roll pulses and the pre-shape strokes uniformly over their ranges (the
    aperture).
    """
    rng = np.random.default_rng([seed, index])
    biased = rng.random() < wrap_bias
    count = WRAP_CANDIDATES if biased else 1
    entries = _draw_entries(region, rng, count, group)
    spins = region.spins[entries] + (rng.random(count) - 0.5) * region.spin_width
    approach = region.normals[entries]
    if tilt is not None:
        approach = tilted_normals(approach, *tilt)
    rotations = palm_rotations(approach, spins)
    slides = rng.uniform(-POSITION_JITTER, POSITION_JITTER, (count, 2))
    centers = region.points[entries] + np.einsum("kij,kj->ki", rotations[:, :, :2], slides)
    choice = 0
    if biased:
        offsets = np.einsum("kji,kj->ki", rotations[:, :, :2], com_object - centers)
        weights = (
            np.exp(-0.5 * np.sum((offsets - WRAP_TARGET_XY) ** 2, axis=1) / WRAP_SIGMA**2) + 1e-12
        )
        choice = int(rng.choice(count, p=weights / weights.sum()))
    yaw, roll = ACTUATORS[5], ACTUATORS[6]
    yaw_pulse = int(rng.integers(yaw.pulse_min, yaw.pulse_max + 1))
    roll_pulse = int(rng.integers(roll.pulse_min, roll.pulse_max + 1))
    finger_preshape, thumb_preshape = (float(v) for v in rng.uniform(0.0, MAX_PRESHAPE, 2))
    position = centers[choice] + palm_gap * approach[choice]
    return PalmSample(
        index,
        se3(rotations[choice], position),
        yaw_pulse,
        roll_pulse,
        finger_preshape,
        thumb_preshape,
    )
