"""Sampling that finds opposing, diverse grasps: a quota per open face and approach, oblique
approaches, hooks for parts resting on something, refinements of near misses, and candidates
that oppose (checked on real, seeded trials)."""

from __future__ import annotations

import dataclasses
import math
from collections import Counter

import numpy as np
import pytest
import trimesh

from assets import asset_path
from operator_ui.cell import default_cell_path
from operator_ui.cell import load as load_cell
from sim import appliance
from sim.candidate_validation import choose_candidates
from sim.executors import InlineExecutor
from sim.generation import GenerationConfig
from sim.generation_trials import build_plan, is_near_miss, refine_near_misses, run_trials
from sim.generation_workers import trials_task
from sim.grasp_opposition import approach_angle, opposes, opposition_cosine
from sim.hand_spec import ALL_LINK_NAMES
from sim.sampling_plan import (
    APPROACHES_PER_FACE,
    KNUCKLE_Y_M,
    REFINE_NORMAL_M,
    REFINE_PER_PARENT,
    REFINE_SLIDE_M,
    REFINE_SPIN_RAD,
    REFINE_TILT_RAD,
    TILT_RAD,
    draw_in_stratum,
    draw_sample,
    refine_sample,
)
from sim.scene_spec import appliance_scene_specs, mesh_scene_spec
from sim.transforms import rotation_angle_between
from sim.wrist import arm_wrist

MICROWAVE = asset_path("appliances", "microwave", "microwave.yaml")


@pytest.fixture(scope="module")
def cube_spec(tmp_path_factory):
    path = tmp_path_factory.mktemp("cube") / "cube.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(path)
    return mesh_scene_spec(path, mass=0.1, name="cube")


@pytest.fixture(scope="module")
def cube_plan(cube_spec):
    return build_plan(cube_spec, GenerationConfig(seed=1), InlineExecutor(), 1)


@pytest.fixture(scope="module")
def microwave_specs():
    wrist = arm_wrist(load_cell(default_cell_path()).tool0_T_palm)
    specs = appliance_scene_specs(appliance.load(MICROWAVE))
    return {s.component: dataclasses.replace(s, wrist=wrist) for s in specs}


@pytest.fixture(scope="module")
def cube_trials(cube_spec, cube_plan):
    """600 real trials of the free-standing cube (seed 1)."""
    outcomes, _ = run_trials(
        cube_spec, cube_plan, GenerationConfig(trials=600, seed=1), InlineExecutor(), 1, 0.0, None
    )
    return outcomes


def test_every_open_face_of_a_free_cube_gets_its_quota(cube_plan) -> None:
    region = cube_plan.region
    assert len(region.group_normals) == 6  # nothing around it: all six faces are open
    assert cube_plan.hook is None  # nothing under it either
    assert cube_plan.strata == 6 * APPROACHES_PER_FACE
    assert cube_plan.cycle == tuple(range(cube_plan.strata))  # every approach of a free cube
    # The region itself is area-uniform: its entries are not all on one face.
    assert set(np.bincount(region.groups, minlength=6)) != {0}
    faces = Counter()
    for index in range(cube_plan.strata * 20):
        face, approach = divmod(cube_plan.stratum_of(index), APPROACHES_PER_FACE)
        sample = draw_sample(cube_plan, np.zeros(3), seed=1, index=index, palm_gap=0.0)
        if approach == 0:  # a straight approach: the palm faces the face drawn
            np.testing.assert_allclose(
                sample.object_T_palm[:3, 2], -region.group_normals[face], atol=1e-9
            )
        faces[face] += 1
    assert sorted(faces) == list(range(6))
    assert set(faces.values()) == {20 * APPROACHES_PER_FACE}  # the same share each


def test_oblique_approaches_are_tilted_30_to_50_degrees(cube_plan) -> None:
    normals = cube_plan.region.group_normals
    tilts = []
    for index in range(cube_plan.strata * 10):
        face, approach = divmod(cube_plan.stratum_of(index), APPROACHES_PER_FACE)
        sample = draw_sample(cube_plan, np.zeros(3), seed=1, index=index, palm_gap=0.0)
        angle = math.acos(np.clip(-normals[face] @ sample.object_T_palm[:3, 2], -1, 1))
        if approach == 0:
            assert angle < 1e-6
        else:
            tilts.append(angle)
            towards = cube_plan.tilt_direction(face, approach)
            assert sample.object_T_palm[:3, 2] @ towards < 0  # leaning away from that side
    assert TILT_RAD[0] - 1e-6 <= min(tilts) and max(tilts) <= TILT_RAD[1] + 1e-6


def test_a_part_on_posts_gets_hooks_a_free_one_none(microwave_specs) -> None:
    spec = microwave_specs["C"]
    plan = build_plan(spec, GenerationConfig(seed=0), InlineExecutor(), 1)
    assert plan.hook is not None
    np.testing.assert_allclose(plan.hook.up, [0.0, 0.0, 1.0], atol=1e-9)
    hook = plan.strata - 1  # whether the housing leaves room for them is the probes' call
    hooks = [draw_in_stratum(plan, hook, spec.com_object, 0, i, 0.0) for i in range(40)]
    vertices = plan.hook.vertices
    for sample in hooks:
        pose = sample.object_T_palm
        np.testing.assert_allclose(pose[:3, 2], [0.0, 0.0, -1.0], atol=1e-9)  # palm down
        fingers = pose[:3, 1]
        knuckles = pose[:3, 3] @ fingers + KNUCKLE_Y_M
        edge = np.max(vertices @ fingers)
        assert -0.0101 <= knuckles - edge <= 0.0251  # knuckle line at or past the edge
        assert 0.35 <= sample.finger_preshape <= 0.75  # pre-curled deeper than a plain sample
    assert plan.stratum_names()[-1] == "hook"


def test_contact_normals_point_out_of_the_part_at_the_touching_link(cube_spec, cube_trials) -> None:
    checked = 0
    for trial in (t for t in cube_trials if not isinstance(t, str) and t.contact_links):
        assert trial.contact_normals.shape == (len(trial.contact_links), 3)
        np.testing.assert_allclose(np.linalg.norm(trial.contact_normals, axis=1), 1.0, atol=1e-6)
        # Each normal points from the cube (COM at the origin) towards the touching link.
        touching = set(trial.contact_links) | set(trial.surrounding_links)
        order = [n for n in ALL_LINK_NAMES if n in touching]
        centers = {n: trial.points[i] for i, n in enumerate(order)}
        for link, normal in zip(trial.contact_links, trial.contact_normals, strict=True):
            assert centers[link] @ normal > 0.0, (link, centers[link], normal)
        checked += 1
    assert checked > 100


def test_candidates_oppose_and_non_opposing_ones_are_never_validated(cube_trials) -> None:
    caging = [t for t in cube_trials if not isinstance(t, str) and t.caging]
    one_sided = [t for t in caging if not opposes(t)]
    assert caging and one_sided  # the real trials have both kinds
    candidates = choose_candidates(cube_trials, 1000)  # a quota far above what there is
    assert candidates and all(opposes(t) for t in candidates)
    assert {t.index for t in candidates}.isdisjoint(t.index for t in one_sided)
    for t in candidates:  # thumb or palm against a finger, from sides >= 120 degrees apart
        assert opposition_cosine(t.contact_links, t.contact_normals) <= -0.5 + 1e-9
        sides = set(t.contact_links)
        assert sides & {"palm", "thumb_proximal", "thumb_middle", "thumb_distal"}


def test_candidates_come_from_every_approach_that_found_some(cube_trials) -> None:
    candidates = choose_candidates(cube_trials, 12)
    directions = [t.object_T_palm for t in candidates]
    widest = max(approach_angle(a, b) for a in directions for b in directions)
    assert widest >= math.radians(30.0)
    for i, a in enumerate(candidates):
        for b in candidates[i + 1 :]:
            distance = np.linalg.norm(a.object_T_palm[:3, 3] - b.object_T_palm[:3, 3])
            assert distance >= 0.01 or rotation_angle_between(
                a.object_T_palm, b.object_T_palm
            ) >= math.radians(15.0)


def test_near_misses_are_refined_locally(cube_spec, cube_trials) -> None:
    near = [t for t in cube_trials if not isinstance(t, str) and is_near_miss(t)]
    assert near
    refined = refine_near_misses(
        cube_spec, cube_trials, GenerationConfig(trials=600, seed=1), InlineExecutor(), 1
    )
    assert len(refined) % REFINE_PER_PARENT == 0 and refined
    parent = near[0]
    for k in range(REFINE_PER_PARENT):
        sample = refine_sample(parent, seed=1, k=k)
        shift = sample.object_T_palm[:3, 3] - parent.object_T_palm[:3, 3]
        assert np.linalg.norm(shift) <= math.hypot(REFINE_SLIDE_M * math.sqrt(2), REFINE_NORMAL_M)
        turn = rotation_angle_between(sample.object_T_palm, parent.object_T_palm)
        assert turn <= REFINE_SPIN_RAD + 2 * REFINE_TILT_RAD + 1e-9
        assert sample.index != parent.index
    # Refinements are closed and evaluated like any trial, and some are opposing caging grasps.
    trials = [o for o in refined if not isinstance(o, str)]
    assert trials and any(t.caging and opposes(t) for t in trials)


def test_trials_of_a_chunk_do_not_depend_on_the_chunking(cube_spec, cube_plan) -> None:
    config = GenerationConfig(seed=1).trial
    whole = trials_task(cube_spec, cube_plan, 1, 0, 12, config)
    split = trials_task(cube_spec, cube_plan, 1, 0, 5, config) + trials_task(
        cube_spec, cube_plan, 1, 5, 12, config
    )
    assert [getattr(o, "index", o) for o in whole] == [getattr(o, "index", o) for o in split]


def test_biased_samples_put_the_com_where_the_hand_wraps_it(cube_plan) -> None:
    from sim.sampling_region import WRAP_SIGMA, WRAP_TARGET_XY, sample_palm_pose
    from sim.transforms import invert

    def near_target(wrap_bias: float) -> float:
        hits = 0
        for index in range(400):
            sample = sample_palm_pose(
                cube_plan.region, np.zeros(3), 5, index, 0.0, wrap_bias=wrap_bias, group=0
            )
            com_in_palm = (invert(sample.object_T_palm) @ np.array([0.0, 0.0, 0.0, 1.0]))[:2]
            hits += np.linalg.norm(com_in_palm - WRAP_TARGET_XY) < 2 * WRAP_SIGMA
        return hits / 400

    assert near_target(1.0) > 2 * near_target(0.0)


def test_neighbours_of_a_grasp_are_the_same_grasp_slid_across_the_fingers(cube_trials) -> None:
    from sim.at_selection import are_distinct
    from sim.sampling_plan import NEIGHBOUR_SLIDES_M, neighbour_sample

    parent = next(t for t in cube_trials if not isinstance(t, str) and t.caging)
    samples = [neighbour_sample(parent, k) for k in range(len(NEIGHBOUR_SLIDES_M))]
    for slide, sample in zip(NEIGHBOUR_SLIDES_M, samples, strict=True):
        np.testing.assert_allclose(sample.object_T_palm[:3, :3], parent.object_T_palm[:3, :3])
        shift = sample.object_T_palm[:3, 3] - parent.object_T_palm[:3, 3]
        np.testing.assert_allclose(shift, slide * parent.object_T_palm[:3, 0], atol=1e-12)
        assert sample.index != parent.index
    poses = [parent.object_T_palm] + [s.object_T_palm for s in samples]
    for i, a in enumerate(poses):
        for b in poses[i + 1 :]:
            assert are_distinct(a, b)  # each a pose of its own in the set's sense
