"""`atconsole generate`: AT sets for the shipped microwave's components or for a mesh file."""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys

from tqdm import tqdm

logger = logging.getLogger(__name__)


def add_generate_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--component", default="all", help="component of the appliance (A, B, C) or 'all'"
    )
    parser.add_argument(
        "--appliance", default=None, help="appliance YAML (default: the shipped microwave)"
    )
    parser.add_argument(
        "--mesh", default=None, help="a component mesh (STL/OBJ/PLY/GLB) outside any appliance"
    )
    parser.add_argument("--units", default="m", help="units of --mesh: m, cm, mm, in (default m)")
    parser.add_argument(
        "--com", type=float, nargs=3, default=None, help="COM of --mesh in its frame (m)"
    )
    parser.add_argument(
        "--mass", type=float, default=0.3, help="mass of --mesh in kg, for its validation"
    )
    parser.add_argument(
        "--extraction",
        type=float,
        nargs=3,
        default=(0.0, 0.0, 1.0),
        help="extraction direction of --mesh in its frame (default +z)",
    )
    parser.add_argument(
        "--trials", type=int, default=None, help="trials per component (default 1500)"
    )
    parser.add_argument(
        "--keep", type=int, default=None, help="most ATs kept per component (default 20)"
    )
    parser.add_argument(
        "--candidates",
        type=int,
        default=None,
        help="caging trials validated dynamically per component (default 48)",
    )
    parser.add_argument(
        "--cell",
        default=None,
        help="check the wrist of this cell file's hand mounting behind the hand (the flange and "
        "the arm's links T and B) instead of the flange of the default mounting",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--workers", type=int, default=None, help="worker processes (default: all cores)"
    )
    parser.add_argument("--out", default="ats.json", help="output AT file (JSON)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run_generate(args: argparse.Namespace) -> int:
    from assets import asset_path
    from sim import appliance as appliance_data
    from sim.at_file import dump
    from sim.errors import SimError
    from sim.generation import GenerationConfig, appliance_scene_specs, generate, mesh_scene_spec

    chosen = {"trials": args.trials, "keep": args.keep, "candidates": args.candidates}
    overrides = {k: v for k, v in chosen.items() if v is not None}
    config = GenerationConfig(seed=args.seed, workers=args.workers, **overrides)
    try:
        if args.mesh:
            specs = [
                mesh_scene_spec(
                    args.mesh,
                    args.units,
                    args.com,
                    mass=args.mass,
                    extraction_direction=args.extraction,
                )
            ]
        else:
            path = args.appliance or asset_path("appliances", "microwave", "microwave.yaml")
            appliance = appliance_data.load(path)
            names = None if args.component == "all" else [appliance.component(args.component).name]
            specs = appliance_scene_specs(appliance, names)
        if args.cell:
            from operator_ui.cell import load as load_cell
            from operator_ui.errors import CellLayoutError
            from sim.wrist import arm_wrist

            try:
                wrist = arm_wrist(load_cell(args.cell).tool0_T_palm)
            except CellLayoutError as e:
                raise SimError(str(e)) from e
            specs = [dataclasses.replace(spec, wrist=wrist) for spec in specs]
        sets = []
        for spec in specs:
            with tqdm(
                total=config.trials,
                desc=f"component {spec.component}",
                unit="trial",
                disable=args.no_progress,
                file=sys.stderr,
            ) as bar:

                def progress(done: int, total: int, caging: int, bar: tqdm = bar) -> None:
                    bar.n = done
                    bar.set_postfix(caging=caging, refresh=False)
                    bar.refresh()

                at_set = generate(spec, config, progress)
            sets.append(at_set)
            stats = at_set.stats
            logger.info(
                "%s: %d ATs from %d caging of %d trials "
                "(%d samples, %s rejected by pre-check) in %.1f s; %s",
                spec.component,
                len(at_set.templates),
                stats.caging_trials,
                stats.trials_run,
                stats.samples_drawn,
                sum(stats.rejected_precheck.values()),
                stats.wall_time_s,
                stats.validation.verdict,
            )
        dump(sets, args.out)
    except (SimError, FileNotFoundError) as e:
        logger.error("%s", e)
        return 2
    logger.info("wrote %s", args.out)
    return 0
