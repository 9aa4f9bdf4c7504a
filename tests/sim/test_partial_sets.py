"""Generation hands out the set of the grasps validated so far as they are validated, so the
first ATs can be shown long before the whole set."""

from __future__ import annotations

import trimesh

from sim.affordance_template import ATSet
from sim.generation import GenerationConfig, generate
from sim.scene_spec import mesh_scene_spec


def test_partial_sets_grow_with_each_grasp_that_holds_and_end_at_the_set(tmp_path) -> None:
    path = tmp_path / "cube.stl"
    trimesh.creation.box((0.05, 0.05, 0.05)).export(path)
    spec = mesh_scene_spec(path, mass=0.1, name="cube")
    partials: list[ATSet] = []
    final = generate(
        spec,
        GenerationConfig(trials=48, keep=12, candidates=12, seed=3, workers=1),
        partial=partials.append,
    )
    assert final.templates and partials
    extracting = [p.stats.validation.extracted for p in partials]
    assert extracting == sorted(set(extracting)) and extracting[0] >= 1  # one more each time
    assert extracting[-1] == final.stats.validation.extracted
    # The quota of 12 sampled candidates, then the neighbours of those that held.
    neighbours = final.stats.sampling["neighbours"]["validated"]
    assert partials[0].stats.validation.candidates < final.stats.validation.candidates
    assert final.stats.validation.candidates == 12 + neighbours
    for p in partials:
        assert p.templates and all(t.validation.extracted for t in p.templates)
        assert p.stats.trials_run == final.stats.trials_run
    # The last partial holds every grasp that extracts: the same ATs as the set.
    assert [t.id for t in partials[-1].templates] == [t.id for t in final.templates]
