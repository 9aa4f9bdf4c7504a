"""Re-validate the ATs of an AT file on the shipped microwave with the current validation
(docs/grasp_validation.md): per AT the squeeze's displacement, the verdict, directions held and,
with --characterize, the extraction margin and the perturbed runs' pass rate.

    python scripts/revalidate_ats.py tests/data/default_cell_ats.json --iterations 1000
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import replace

from assets import asset_path
from sim import appliance, at_file
from sim.generation_workers import validation_scene_for
from sim.grasp_command import joint_vector
from sim.scene_spec import appliance_scene_specs
from sim.validation_types import ValidationConfig


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("at_file")
    parser.add_argument("--iterations", type=int, default=ValidationConfig().solver_iterations)
    parser.add_argument("--grip", type=float, default=1.0, help="share of the rated pull")
    parser.add_argument("--characterize", action="store_true", help="margin and perturbed runs")
    args = parser.parse_args()
    config = replace(ValidationConfig(), solver_iterations=args.iterations, grip=args.grip)
    microwave = appliance.load(asset_path("appliances", "microwave", "microwave.yaml"))
    specs = {s.component: s for s in appliance_scene_specs(microwave)}
    for at_set in at_file.load(args.at_file):
        spec = specs[at_set.component]
        scene = validation_scene_for(spec, config)
        for at in at_set.templates:
            job = (
                spec.target.world_T_body @ at.object_T_palm,
                joint_vector(at.joint_positions),
                joint_vector(at.target_joint_positions),
            )
            started = time.perf_counter()
            v = scene.validate(*job)
            if args.characterize:
                v = scene.characterize(*job, v)
            margin = "-" if v.extraction_margin_n is None else f"{v.extraction_margin_n:.1f} N"
            rate = "-" if v.robustness_pass_rate is None else f"{v.robustness_pass_rate:.2f}"
            print(
                f"{at.id}: squeeze {1000 * v.settle_translation_m:.1f} mm "
                f"{math.degrees(v.settle_rotation_rad):.1f} deg, extracted {v.extracted}, "
                f"held {v.directions_held}/6, margin {margin}, perturbed runs {rate} "
                f"({time.perf_counter() - started:.1f} s)",
                flush=True,
            )


if __name__ == "__main__":
    main()
