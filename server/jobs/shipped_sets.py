"""The shipped microwave's AT sets for the default cell, shipped as data.

`scripts/generate_shipped_sets` (this module's `main`) generates them exactly as the console's
jobs would on a fresh data dir (the default cell's wrist behind the hand, the default settings'
trials, keep, candidates and seed 0) and writes assets/appliances/microwave/default_cell_ats.json;
each set carries the digest of its generator's inputs (sim/generation_inputs.py). On a fresh
data dir the job runner stores a shipped set instead of regenerating it when the digest of the
inputs it would generate from is the same (another cell's mounting, other settings, changed
meshes, hand or generator code all give another digest, and the part is generated as before);
tests/sim/test_shipped_sets.py fails when the inputs change without the file being regenerated.
"""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from collections.abc import Sequence
from pathlib import Path

from sim.affordance_template import ATSet
from sim.errors import ATFileError
from sim.generation import GenerationConfig
from sim.generation_inputs import INPUTS_DIGEST_KEY, inputs_digest
from sim.scene_spec import SceneSpec

logger = logging.getLogger(__name__)

SHIPPED_SETS = ("appliances", "microwave", "default_cell_ats.json")
SHIPPED_APPLIANCE = ("appliances", "microwave", "microwave.yaml")
DEFAULT_CELL = ("cell", "default_cell.yaml")


def shipped_sets_path() -> Path:
    """Where the shipped sets live (it need not exist yet)."""
    from assets import asset_path

    return asset_path(*SHIPPED_SETS[:-1]) / SHIPPED_SETS[-1]


def default_cell_specs(names: Sequence[str] | None = None) -> list[SceneSpec]:
    """The shipped microwave's generation scenes with the default cell's wrist behind the hand,
    as the console's jobs build them on a fresh data dir."""
    from assets import asset_path
    from operator_ui.cell import load as load_cell
    from sim import appliance as appliance_data
    from sim.scene_spec import appliance_scene_specs
    from sim.wrist import arm_wrist

    wrist = arm_wrist(load_cell(asset_path(*DEFAULT_CELL)).tool0_T_palm)
    appliance = appliance_data.load(asset_path(*SHIPPED_APPLIANCE))
    return [dataclasses.replace(s, wrist=wrist) for s in appliance_scene_specs(appliance, names)]


def shipped_config(workers: int | None = None) -> GenerationConfig:
    """The run of the console's jobs under the default settings (seed 0)."""
    from server.core.settings import Settings

    defaults = {name: field.default for name, field in Settings.model_fields.items()}
    return GenerationConfig(
        trials=defaults["generation_trials"],
        keep=defaults["generation_keep"],
        candidates=defaults["generation_candidates"],
        seed=0,
        workers=workers,
    )


def matching_shipped_set(
    spec: SceneSpec, config: GenerationConfig, path: Path | None = None
) -> ATSet | None:
    """The shipped set of `spec`'s component if it was generated from the very inputs `spec`
    and `config` give (same digest), else None (the reason is logged)."""
    from sim import at_file

    path = path or shipped_sets_path()
    if not path.is_file():
        logger.info("no shipped AT sets at %s", path)
        return None
    try:
        sets = at_file.load(path)
    except ATFileError as e:
        logger.warning("shipped AT sets unusable: %s", e)
        return None
    found = [s for s in sets if s.component == spec.component and s.appliance == spec.appliance]
    if not found:
        return None
    wanted = inputs_digest(spec, config)
    if found[0].parameters.get(INPUTS_DIGEST_KEY) != wanted:
        logger.info(
            "shipped set of %s was generated from other inputs: it is generated afresh",
            spec.component,
        )
        return None
    return found[0]


def generate_shipped(out: Path, workers: int | None, progress: bool = True) -> list[ATSet]:
    """Generate every shipped part's set for the default cell and write them to `out`."""
    from sim import at_file
    from sim.executors import executor_session
    from sim.generation import generate

    config = shipped_config(workers)
    sets = []
    with executor_session(config.executor, workers):
        for spec in default_cell_specs():
            at_set = generate(spec, config)
            logger.info(
                "%s: %d ATs in %.1f s; %s",
                spec.component,
                len(at_set.templates),
                at_set.stats.wall_time_s,
                at_set.stats.validation.verdict,
            )
            sets.append(at_set)
    at_file.dump(sets, out)
    return sets


def stale_components(path: Path | None = None) -> list[str]:
    """The shipped parts whose set is missing from the file or was generated from other
    inputs than the current ones."""
    return [
        spec.component
        for spec in default_cell_specs()
        if matching_shipped_set(spec, shipped_config(), path) is None
    ]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="generate_shipped_sets",
        description="Regenerate the shipped microwave's AT sets for the default cell.",
    )
    parser.add_argument("--out", type=Path, default=None, help="default: the shipped file")
    parser.add_argument("--workers", type=int, default=None, help="default: all cores")
    parser.add_argument(
        "--check", action="store_true", help="only say which sets are stale (exit 1 if any)"
    )
    args = parser.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(levelname)s %(message)s")
    out = args.out or shipped_sets_path()
    if args.check:
        stale = stale_components(out)
        sys.stdout.write(("stale: " + ", ".join(stale) if stale else "up to date") + "\n")
        return 1 if stale else 0
    generate_shipped(out, args.workers)
    logger.info("wrote %s", out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
