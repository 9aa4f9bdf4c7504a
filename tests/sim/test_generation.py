"""The generation pipeline, the AT file format and the shipped assets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from assets import asset_path
from sim import appliance, at_file
from sim.component_mesh import load_component_mesh
from sim.errors import AssetError, ATFileError, MeshError
from sim.generation import GenerationConfig, generate
from sim.hand_urdf import build_hand_urdf
from sim.microwave_builder import build
from sim.scene_spec import appliance_scene_specs, mesh_scene_spec
from sim.validation_types import ValidationConfig

MICROWAVE = asset_path("appliances", "microwave", "microwave.yaml")


@pytest.fixture(scope="module")
def spec_c(tmp_path_factory):
    """A 5 cm cube of 0.1 kg, free-standing, lifted along +z: a part the hand can hold."""
    path = tmp_path_factory.mktemp("cube") / "cube.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(path)
    return mesh_scene_spec(path, mass=0.1, name="cube")


@pytest.fixture(scope="module")
def set_one_worker(spec_c):
    return generate(spec_c, GenerationConfig(trials=48, keep=8, candidates=12, seed=3, workers=1))


def assert_same_set(first, second) -> None:
    """The same ATs (ids, poses, actuation, d_h) from the same samples and pre-check."""
    assert [t.id for t in first.templates] == [t.id for t in second.templates]
    for a, b in zip(first.templates, second.templates, strict=True):
        np.testing.assert_array_equal(a.object_T_palm, b.object_T_palm)
        assert a.actuation == b.actuation and a.d_h == b.d_h
    assert first.stats.samples_drawn == second.stats.samples_drawn
    assert first.stats.rejected_precheck == second.stats.rejected_precheck


def test_same_seed_same_set_whatever_the_worker_count(spec_c, set_one_worker) -> None:
    two = generate(spec_c, GenerationConfig(trials=48, keep=8, candidates=12, seed=3, workers=2))
    assert_same_set(two, set_one_worker)


def test_generated_set_is_consistent(set_one_worker) -> None:
    s = set_one_worker
    assert s.stats.trials_run == 48
    assert s.stats.samples_drawn == 48 + sum(s.stats.rejected_precheck.values())
    assert len(s.templates) >= 2
    assert all(t.caging for t in s.templates)
    normalized = [t.d_h_normalized for t in s.templates]
    assert min(normalized) == 0.0 and max(normalized) == 1.0
    best = min(s.templates, key=lambda t: t.d_h)
    worst = max(s.templates, key=lambda t: t.d_h)
    assert best.color == (1.0, 0.0, 0.0) and worst.color == (0.0, 0.0, 1.0)
    # Only grasps that extracted the part are offered, ranked by the perturbed runs' pass rate,
    # then the extraction margin, directions held and d_h; each carries its margin and rate.
    assert all(t.validation.extracted for t in s.templates)
    order = [
        (
            -(t.validation.robustness_pass_rate or 0.0),
            -(t.validation.extraction_margin_n or 0.0),
            -t.validation.directions_held,
            t.d_h,
        )
        for t in s.templates
    ]
    assert order == sorted(order)
    for t in s.templates:
        assert t.validation.extraction_margin_n is not None
        assert t.validation.robustness_runs >= 16 and t.validation.robustness_pass_rate is not None
    v = s.stats.validation
    assert 0 < v.candidates <= s.stats.caging_trials and 0 <= v.extracted <= v.candidates
    assert sum(row["attempts"] for row in v.table_i.values()) == v.candidates
    assert v.verdict.startswith(("meets", "BELOW"))
    for t in s.templates:
        assert 0.0 <= t.robustness <= 1.0 and len(t.validation.holds) == 6
        assert t.target_joint_positions.keys() == t.joint_positions.keys()
        assert all(
            t.target_joint_positions[n] >= t.joint_positions[n] - 1e-12 for n in t.joint_positions
        )  # the commanded posture is the contact posture plus a preload
        assert all(c >= k for c, k in zip(t.actuation[:5], t.contact_actuation[:5], strict=True))
        assert t.actuation[5:] == t.contact_actuation[5:]  # thumb yaw and roll stay put
        assert np.isclose(
            np.linalg.norm(t.object_T_palm[:3, 3] - t.approach.object_T_pregrasp[:3, 3]),
            t.approach.standoff_m,
        )
    torques = s.parameters["flexion_torque_nm"]
    assert len(torques) == 15 and all(0.1 < t <= 3.0 for t in torques.values())
    assert s.parameters["friction_pair"] == 0.5


def test_json_round_trip(tmp_path: Path, set_one_worker) -> None:
    path = tmp_path / "ats.json"
    at_file.dump([set_one_worker], path)
    (loaded,) = at_file.load(path)
    assert loaded.component == "cube"
    assert [t.id for t in loaded.templates] == [t.id for t in set_one_worker.templates]
    for a, b in zip(loaded.templates, set_one_worker.templates, strict=False):
        np.testing.assert_allclose(a.object_T_palm, b.object_T_palm, atol=1e-8)
        np.testing.assert_allclose(a.points, b.points, atol=1e-8)
        assert a.actuation == b.actuation and a.quality == b.quality
        assert a.joint_positions.keys() == b.joint_positions.keys()


def _valid_document(tmp_path: Path, set_one_worker) -> dict:
    path = tmp_path / "ok.json"
    at_file.dump([set_one_worker], path)
    return json.loads(path.read_text())


@pytest.mark.parametrize(
    ("mutate", "message"),
    [
        (lambda d: d.update(version=99), "unsupported version"),
        (lambda d: d.update(version=1), "never shown to hold; regenerate"),
        (lambda d: d["sets"][0]["ats"][0].update(robustness=0.123), "does not match"),
        (lambda d: d["sets"][0]["ats"][0]["validation"]["holds"].pop("+x"), "directions"),
        (lambda d: d["sets"][0]["ats"][0].pop("target_joint_positions"), "missing field"),
        (lambda d: d["sets"][0]["ats"][0]["approach"].pop("object_T_pregrasp"), "missing"),
        (lambda d: d["sets"][0]["ats"][0].pop("d_h"), "missing field 'd_h'"),
        (lambda d: d["sets"][0]["ats"][0].update(actuation=[1, 2, 3]), "7 integer pulses"),
        (lambda d: d["sets"][0]["ats"][0].update(actuation=[0, 0, 0, 0, 99999, 0, 0]), "outside"),
        (
            lambda d: d["sets"][0]["ats"][0]["object_T_palm"][0].__setitem__(0, 5.0),
            "not a rigid transform",
        ),
        (lambda d: d["sets"][0]["ats"][0].update(quality="Great"), "is not one of"),
        (lambda d: d["sets"][0]["ats"][0].update(points=[[0, 0, "x"]]), "not a numeric array"),
    ],
)
def test_malformed_at_file_gives_clear_error(
    tmp_path: Path, set_one_worker, mutate, message: str
) -> None:
    document = _valid_document(tmp_path, set_one_worker)
    mutate(document)
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(document))
    with pytest.raises(ATFileError, match=message):
        at_file.load(bad)


def test_not_json_gives_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ATFileError, match="not valid JSON"):
        at_file.load(bad)


def test_generation_on_an_arbitrary_mesh(tmp_path: Path) -> None:
    path = tmp_path / "cylinder.stl"
    trimesh.creation.cylinder(radius=0.02, height=0.08, sections=24).export(path)
    at_set = generate(mesh_scene_spec(path), GenerationConfig(trials=32, keep=5, workers=1))
    assert at_set.appliance is None and at_set.stats.trials_run == 32
    assert all(t.caging for t in at_set.templates)


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (
            b"solid x\nendsolid x\n",
            "expected a triangle mesh|has 0 vertices|holds no triangle mesh",
        ),
        (b"\x00" * 10, "cannot parse|holds no triangle mesh|has 0 vertices"),
    ],
)
def test_malformed_mesh_gives_clear_error(tmp_path: Path, content: bytes, message: str) -> None:
    path = tmp_path / "bad.stl"
    path.write_bytes(content)
    with pytest.raises(MeshError, match=message):
        load_component_mesh(path)


def test_mesh_in_wrong_units_and_nan_are_refused(tmp_path: Path) -> None:
    path = tmp_path / "box.stl"
    trimesh.creation.box((50.0, 40.0, 30.0)).export(path)  # millimetres
    with pytest.raises(MeshError, match="check the units"):
        load_component_mesh(path, "m")
    assert load_component_mesh(path, "mm").extents.max() == pytest.approx(0.05)
    obj = tmp_path / "nan.obj"
    obj.write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    with pytest.raises(MeshError, match="non-finite"):
        load_component_mesh(obj)


def _surface_distance(a: trimesh.Trimesh, b: trimesh.Trimesh, samples: int = 1500) -> float:
    """Largest distance (m) from points sampled on either surface to the other surface."""
    worst = 0.0
    for source, target in ((a, b), (b, a)):
        points, _ = trimesh.sample.sample_surface(source, samples, seed=0)
        _, distance, _ = trimesh.proximity.closest_point_naive(target, points)
        worst = max(worst, float(distance.max()))
    return worst


def assert_same_solid(generated: trimesh.Trimesh, shipped: trimesh.Trimesh, name: str) -> None:
    """Same solid, whatever the boolean kernel's triangulation: watertight volume, bounds,
    volume and area, and every surface point of each within 0.1 mm of the other."""
    assert generated.is_volume, f"{name}: not a watertight volume"
    np.testing.assert_allclose(generated.bounds, shipped.bounds, atol=1e-5, err_msg=name)
    assert generated.volume == pytest.approx(shipped.volume, rel=1e-4), name
    assert generated.area == pytest.approx(shipped.area, rel=1e-4), name
    assert _surface_distance(generated, shipped) < 1e-4, name


def test_shipped_assets_are_what_the_generators_write(tmp_path: Path) -> None:
    assert asset_path("hand", "dhand5st.urdf").read_text() == build_hand_urdf()
    build(tmp_path)
    shipped = MICROWAVE.parent
    assert (tmp_path / "microwave.yaml").read_text() == (shipped / "microwave.yaml").read_text()
    for name in ("component_A.stl", "component_B.stl", "component_C.stl"):
        assert_same_solid(trimesh.load(tmp_path / name), trimesh.load(shipped / name), name)


def test_a_changed_part_fails_the_geometry_comparison() -> None:
    shipped = trimesh.load(MICROWAVE.parent / "component_A.stl")
    top_centre = [0.0, 0.0, shipped.bounds[1][2]]
    pocket = trimesh.creation.box(
        (0.01, 0.01, 0.01), trimesh.transformations.translation_matrix(top_centre)
    )
    notched = trimesh.boolean.difference([shipped, pocket], engine="manifold")
    assert notched.volume < shipped.volume - 4e-7  # a 10 x 10 x 5 mm pocket was cut
    with pytest.raises(AssertionError):
        assert_same_solid(notched, shipped, "A with a 5 mm deep pocket")
    assert_same_solid(shipped.copy(), shipped, "A itself")


def test_microwave_components_have_mass_com_pose_and_extraction() -> None:
    data = appliance.load(MICROWAVE)
    assert [c.name for c in data.components] == ["A", "B", "C"]
    for component in data.components:
        assert component.mass > 0 and np.isclose(
            np.linalg.norm(component.extraction_direction), 1.0
        )
        mesh = load_component_mesh(component.mesh_path)
        assert mesh.is_volume
        assert np.all(component.com_object >= mesh.bounds[0]) and np.all(
            component.com_object <= mesh.bounds[1]
        )
    assert data.component("C").mass > data.component("A").mass  # C is the heavy one
    with pytest.raises(AssetError, match="no component 'Z'"):
        data.component("Z")


def test_a_part_no_grasp_holds_gets_no_at_and_says_why(tmp_path: Path) -> None:
    path = tmp_path / "anvil.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(path)
    heavy = mesh_scene_spec(path, mass=50.0, name="anvil")  # 490 N of weight
    # An arm that holds the palm with at most 200 N can neither lift it from below nor push it:
    # and 2 N m fingers cannot hold 490 N by friction.
    weak_arm = ValidationConfig(palm_constraint_force_n=200.0)
    at_set = generate(
        heavy,
        GenerationConfig(trials=32, keep=8, candidates=6, workers=1, validation=weak_arm),
    )
    v = at_set.stats.validation
    assert at_set.stats.caging_trials > 0 and v.candidates > 0
    assert v.extracted == 0 and at_set.templates == ()
    assert v.verdict.startswith("BELOW target: none of") and "50 kg" in v.verdict


def test_the_shipped_parts_sets_are_validated_and_say_how_they_fare() -> None:
    (spec,) = appliance_scene_specs(appliance.load(MICROWAVE), ["B"])
    assert spec.mass == pytest.approx(0.18) and spec.extraction_direction == (0.0, 0.0, 1.0)
    # Enough trials for opposing caging candidates on the faces and approaches sampled in turn
    # (only those are validated).
    at_set = generate(spec, GenerationConfig(trials=300, keep=4, candidates=6, workers=1))
    v = at_set.stats.validation
    assert 0 < v.candidates <= 6 and len(at_set.templates) <= min(4, v.extracted)
    assert (v.extracted > 0) == (len(at_set.templates) > 0)
    assert all(t.validation.extracted for t in at_set.templates)
    assert v.verdict.startswith(("meets", "BELOW"))


def test_the_retry_preload_extracts_nothing_the_tendon_pull_did_not(spec_c) -> None:
    """Under the tendon drive the grip is the tendon's pull, not how far past contact the fingers
    are commanded: a failed grasp validated again at a 0.25 rad preload extracts no more (a
    posture-driven grip would, docs/grasp_validation.md), and the set records the retry."""

    def run(retry: tuple[float, ...]):
        validation = ValidationConfig(preload_rad=0.0, retry_preloads_rad=retry)
        config = GenerationConfig(
            trials=48, keep=12, candidates=12, seed=3, workers=1, validation=validation
        )
        return generate(spec_c, config)

    once, retried = run(()), run((0.25,))
    for run_set in (once, retried):  # the quota of 12, then the neighbours of those that held
        neighbours = run_set.stats.sampling["neighbours"]["validated"]
        assert run_set.stats.validation.candidates == 12 + neighbours
    assert once.stats.validation.extracted >= 1
    assert retried.stats.validation.extracted == once.stats.validation.extracted
    assert retried.parameters["retry_preloads_rad"] == [0.25]
    assert [t.id for t in retried.templates] == [t.id for t in once.templates]

    def preloaded(template) -> bool:
        return any(
            template.target_joint_positions[name] > template.joint_positions[name] + 1e-9
            for name in template.target_joint_positions
        )

    assert not any(preloaded(t) for t in once.templates)  # preload 0: commanded = contact
    assert all(t.validation.extracted for t in retried.templates)
