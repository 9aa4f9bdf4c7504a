"""The validation world's physics: the friction pair is the documented one, the shipped parts sit
in their fixtures under gravity and their retention gives way at its declared figure; the
shipped sets' verdicts do not depend on the solver's iterations."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import trimesh

from assets import asset_path
from sim import appliance
from sim.grasp_command import joint_vector
from sim.grasp_validation import ValidationScene
from sim.hand_spec import ALL_JOINT_NAMES
from sim.physics_scene import BoxObstacle, MeshBody
from sim.retention import Retention
from sim.scene_spec import SceneSpec, appliance_scene_specs, default_hand_urdf
from sim.transforms import se3
from sim.validation_types import PartSpec, ValidationConfig

MICROWAVE = asset_path("appliances", "microwave", "microwave.yaml")
SHIPPED = Path(__file__).resolve().parents[1] / "data" / "default_cell_ats.json"
OPEN = np.zeros(len(ALL_JOINT_NAMES))
AWAY = se3(np.eye(3), [2.0, 2.0, 2.0])  # the hand parked far from everything


def _specs() -> dict[str, SceneSpec]:
    return {s.component: s for s in appliance_scene_specs(appliance.load(MICROWAVE))}


def _scene(spec: SceneSpec, config: ValidationConfig | None = None) -> ValidationScene:
    part = PartSpec(
        spec.target, spec.mass, spec.com_object, np.asarray(spec.extraction_direction),
        spec.retention,
    )  # fmt: skip
    return ValidationScene(spec.hand_urdf, part, spec.boxes, spec.obstacles, config)


def _run(scene: ValidationScene, seconds: float) -> None:
    for _ in range(scene._steps(seconds)):
        scene._step()


def _slides(scene: ValidationScene, tilt_rad: float, start: np.ndarray) -> float:
    """How far (m) the part slides in 1 s with gravity tilted `tilt_rad` off the support's
    normal (+z), starting at rest at `start` (4x4)."""
    p = scene._p
    position, xyzw = start[:3, 3].tolist(), [0.0, 0.0, 0.0, 1.0]
    p.resetBasePositionAndOrientation(scene.part_id, position, xyzw, physicsClientId=scene.client)
    p.resetBaseVelocity(scene.part_id, [0, 0, 0], [0, 0, 0], physicsClientId=scene.client)
    g = 9.81 * np.array([math.sin(tilt_rad), 0.0, -math.cos(tilt_rad)])
    p.setGravity(*g, physicsClientId=scene.client)
    _run(scene, 1.0)
    moved = p.getBasePositionAndOrientation(scene.part_id, physicsClientId=scene.client)[0]
    return float(np.linalg.norm(np.asarray(moved)[:2] - start[:2, 3]))


@pytest.mark.parametrize("support", ["housing", "palm"])
def test_the_friction_pair_is_the_stated_one(support: str) -> None:
    """A 3 cm cube on a housing panel and on the palm: with the pair at 0.5 it stays put with
    gravity 4 degrees inside atan(0.5) = 26.6 degrees and slides 4 degrees beyond (at the 0.25
    that 0.5 on both sides would give, it would slide at 14 degrees)."""
    cube = trimesh.creation.box((0.03, 0.03, 0.03))
    part = PartSpec(
        MeshBody(cube.vertices, cube.faces, np.eye(4)), 0.1, np.zeros(3), np.array([0, 0, 1.0])
    )
    floor = BoxObstacle((0.4, 0.4, 0.01), se3(np.eye(3), [0.0, 0.0, -0.005]))
    scene = ValidationScene(default_hand_urdf(), part, [floor])
    config = scene.config
    assert config.friction == 0.5
    critical = math.atan(config.friction)
    for tilt, still in (
        (critical - math.radians(4.0), True),
        (critical + math.radians(4.0), False),
    ):
        scene._build()
        if support == "housing":
            scene._reset(AWAY, OPEN, OPEN, 1.0)
            start = se3(np.eye(3), [0.0, 0.0, 0.015])
        else:  # palm up, 10 cm over the floor, the cube on its centre
            scene._reset(se3(np.eye(3), [0.0, 0.0, 0.1]), OPEN, OPEN, 1.0)
            start = se3(np.eye(3), [0.0, 0.0, 0.1 + 0.015])
        slid = _slides(scene, -tilt, start)  # towards -x: off the palm's little-finger edge
        if still:
            assert slid < 0.002, (support, math.degrees(tilt), slid)
        else:
            assert slid > 0.01, (support, math.degrees(tilt), slid)
    scene.close()


def test_the_shipped_parts_rest_in_their_fixtures_under_gravity() -> None:
    """No hand: each part, collidable with the housing and under gravity from the first step,
    touches its fixture within 0.1 s; B (on its shelf, between its clips) and C (on its posts)
    settle where they are installed and stay. A, 95 mm of its can cantilevered out of a 15 mm
    sleeve with 3 mm clearance, tips out when nothing holds it: only the hand's grasp does."""
    for name, spec in _specs().items():
        scene = _scene(spec)
        scene._reset(AWAY, OPEN, OPEN, 1.0)
        _run(scene, 0.1)
        touching = {
            c[2] for c in scene._p.getContactPoints(scene.part_id, physicsClientId=scene.client)
        }
        assert touching & set(scene.environment_ids), name
        if name == "A":
            scene.close()
            continue
        _run(scene, 0.4)
        first = scene._part_pose()[:3, 3].copy()
        _run(scene, 0.25)
        drop = float(np.linalg.norm(first - spec.target.world_T_body[:3, 3]))
        assert drop < 0.0035, (name, drop)
        assert np.linalg.norm(scene._part_pose()[:3, 3] - first) < 0.0005, name
        scene.close()


def test_the_clips_hold_b_until_their_break_out_force_and_then_let_go() -> None:
    spec = _specs()["B"]
    retention = spec.retention
    assert retention is not None and retention.kind == "clip"
    scene = _scene(spec)
    weight = spec.mass * 9.81
    for share, out in ((0.7, False), (1.3, True)):
        scene._build()
        scene._reset(AWAY, OPEN, OPEN, 1.0)
        scene.extra_resistance_n = -(weight + share * retention.force_n)  # pulls it out
        _run(scene, 0.3)
        if out:
            assert scene.travel() > 0.01 and scene.retention_state[0]
        else:
            assert scene.travel() < retention.release_m and not scene.retention_state[0]
    scene.close()


def test_a_sleeve_holds_by_friction_until_pulled_harder() -> None:
    """A 0.3 kg block lying on a panel in a sleeve declared as A's is (3 N of sliding friction
    for its first 5 cm), pulled along the panel: 70 % of the friction the sleeve and the panel
    (pair 0.5 times its weight) give moves it less than 2 mm in 0.5 s, 150 % slides it out."""
    block = trimesh.creation.box((0.06, 0.04, 0.04))
    sleeve = Retention("sleeve_friction", ((-0.03, 0.0, 0.0),), 3.0, 0.05, 0.05, "test")
    part = PartSpec(
        MeshBody(block.vertices, block.faces, se3(np.eye(3), [0.0, 0.0, 0.02])),
        0.3, np.zeros(3), np.array([1.0, 0.0, 0.0]), sleeve,
    )  # fmt: skip
    floor = BoxObstacle((0.6, 0.4, 0.01), se3(np.eye(3), [0.0, 0.0, -0.005]))
    scene = ValidationScene(default_hand_urdf(), part, [floor])
    holding = sleeve.force_n + scene.config.friction * 0.3 * 9.81
    for share, out in ((0.7, False), (1.5, True)):
        scene._build()
        scene._reset(AWAY, OPEN, OPEN, 1.0)
        _run(scene, 0.1)
        start = scene.travel()
        scene.extra_resistance_n = -share * holding
        _run(scene, 0.5)
        if out:
            assert scene.travel() > sleeve.clear_m, scene.travel()
        else:
            assert abs(scene.travel() - start) < 0.002, scene.travel() - start
    scene.close()


def test_the_shipped_sets_verdicts_are_the_same_at_300_and_1000_iterations() -> None:
    specs = _specs()
    for at_set in json.loads(SHIPPED.read_text())["sets"]:
        spec = specs[at_set["component"]]
        verdicts = {}
        for iterations in (300, 1000):
            scene = _scene(spec, replace(ValidationConfig(), solver_iterations=iterations))
            found = []
            for at in at_set["ats"]:
                v = scene.validate(
                    spec.target.world_T_body @ np.array(at["object_T_palm"]),
                    joint_vector(at["joint_positions"]),
                    joint_vector(at["target_joint_positions"]),
                )
                found.append((v.extracted, v.directions_held))
            verdicts[iterations] = found
            scene.close()
        assert verdicts[300] == verdicts[1000], (at_set["component"], verdicts)
