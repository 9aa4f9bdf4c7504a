"""`atconsole generate`: AT sets for the shipped microwave's components, for a mesh file or for
a catalogue of appliances, on a process pool or on Ray."""

from __future__ import annotations

import argparse
import dataclasses
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from tqdm import tqdm

from sim.executors import EXECUTOR_KINDS, ExecutorConfig, executor_session

if TYPE_CHECKING:
    from sim.generation import GenerationConfig

logger = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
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
    parser.add_argument(
        "--catalogue",
        default=None,
        help="a folder of appliance YAMLs: one AT file per appliance in --out (a folder, "
        "default DIR/ats), resuming from the parts already done",
    )
    parser.add_argument(
        "--executor",
        choices=EXECUTOR_KINDS,
        default="process",
        help="where trials and validations run: process (a pool on this machine, the default) "
        "or ray (Ray tasks; needs atconsole[ray])",
    )
    parser.add_argument(
        "--ray-address",
        default=None,
        help="Ray cluster of --executor ray, e.g. auto or ray://head:10001 "
        "(default: a local Ray with --workers CPUs)",
    )
    parser.add_argument(
        "--out",
        default=None,
        help="output AT file (JSON, default ats.json); with --catalogue a folder",
    )
    parser.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args: argparse.Namespace) -> int:
    from sim.errors import SimError
    from sim.generation import GenerationConfig

    if args.ray_address and args.executor != "ray":
        logger.error("--ray-address is for --executor ray")
        return 2

    chosen = {"trials": args.trials, "keep": args.keep, "candidates": args.candidates}
    overrides = {k: v for k, v in chosen.items() if v is not None}
    executor = ExecutorConfig(args.executor, args.ray_address)
    config = GenerationConfig(seed=args.seed, workers=args.workers, executor=executor, **overrides)
    try:
        with executor_session(executor, args.workers):
            if args.catalogue:
                return _run_catalogue(args, config)
            _run_sets(args, config)
    except (SimError, FileNotFoundError) as e:
        logger.error("%s", e)
        return 2
    return 0


def _run_catalogue(args: argparse.Namespace, config: GenerationConfig) -> int:
    from server.jobs.catalogue import run_catalogue, summary_table

    folder = Path(args.catalogue)
    out = Path(args.out) if args.out else folder / "ats"
    outcomes = run_catalogue(folder, out, config, not args.no_progress)
    sys.stdout.write(summary_table(outcomes))
    logger.info("AT files in %s", out)
    return 1 if any(o.status == "failed" for o in outcomes) else 0


def _run_sets(args: argparse.Namespace, config: GenerationConfig) -> None:
    """The sets of --mesh, or of --component of --appliance, into one AT file."""
    from assets import asset_path
    from sim import appliance as appliance_data
    from sim.at_file import dump
    from sim.errors import SimError
    from sim.generation import generate
    from sim.scene_spec import appliance_scene_specs, mesh_scene_spec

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
    out = args.out or "ats.json"
    dump(sets, out)
    logger.info("wrote %s", out)
