"""`atconsole calibrate cell`: register the appliance in the cell from points touched with the
pointer on the palm (the arm jogged to each, read from the arm driver) or typed in a file; the
fit and its residuals are printed and stored in the console's database."""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from drivers import build_driver, parse_driver_spec
from drivers.errors import DriverError
from mapping.registration import (
    POINTER_TIP_IN_PALM,
    ApplianceRegistration,
    RegistrationError,
    pointer_tip_in_world,
    register_appliance,
)

logger = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    source = parser.add_mutually_exclusive_group(required=True)
    source.add_argument(
        "--points",
        type=Path,
        help="typed points: YAML/JSON list of {appliance: [x, y, z], world: [x, y, z]} (m)",
    )
    source.add_argument(
        "--arm",
        help='jog the arm to each casing corner: arm driver, a type name or JSON ({"type": ...})',
    )
    parser.add_argument("--cell", default="", help="cell file (default: ATCONSOLE_CELL / shipped)")
    parser.add_argument(
        "--pointer-tip",
        type=float,
        nargs=3,
        default=POINTER_TIP_IN_PALM,
        metavar=("X", "Y", "Z"),
        help="pointer tip in the palm frame (m), default 0 0.15 0",
    )
    parser.add_argument("--note", default="", help="stored with the registration")
    parser.add_argument("--dry-run", action="store_true", help="fit and print, store nothing")


def load_point_pairs(path: Path) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(appliance points, world points), each (N, 3) m, from a typed point file."""
    try:
        data = yaml.safe_load(path.read_text())
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as e:
        raise RegistrationError(f"cannot read point file {path}: {e}") from e
    if not isinstance(data, list) or not all(isinstance(p, dict) for p in data):
        raise RegistrationError(
            f"{path}: expected a list of {{appliance: [x, y, z], world: [x, y, z]}} entries"
        )
    try:
        appliance = [p["appliance"] for p in data]
        world = [p["world"] for p in data]
    except KeyError as e:
        raise RegistrationError(f"{path}: an entry lacks {e.args[0]!r}") from e
    return _as_array(appliance, path), _as_array(world, path)


def _as_array(values: list[Any], path: Path) -> NDArray[np.float64]:
    try:
        return np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise RegistrationError(f"{path}: points must be 3 numbers (m) each") from e


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _jog(args: argparse.Namespace, cell: Any) -> tuple[list[Any], list[Any]]:
    from mapping.arm_kinematics import ArmKinematics
    from server.calibration.cell_registration import casing_corners
    from sim import appliance as appliance_data

    appliance = appliance_data.load(cell.appliance_path)
    palm = ArmKinematics(tool0_T_tool=cell.tool0_T_palm)
    arm = build_driver("arm", parse_driver_spec(args.arm, "arm"))
    touched, world = [], []
    with arm:
        for corner in casing_corners(list(appliance.panels)):
            label = "(" + ", ".join(f"{v:+.3f}" for v in corner) + ") m"
            answer = input(f"Jog the pointer tip onto the casing corner {label}; Enter = record, "
                           "s = skip, q = done: ").strip().lower()  # fmt: skip
            if answer == "q":
                break
            if answer == "s":
                continue
            q = np.asarray(arm.read_state().positions, dtype=np.float64)
            tip = pointer_tip_in_world(cell.world_T_torso, palm, q, args.pointer_tip)
            touched.append(corner)
            world.append(tip)
            _say(f"  recorded at ({tip[0]:+.4f}, {tip[1]:+.4f}, {tip[2]:+.4f}) m in the world")
    return touched, world


def _report(fit: ApplianceRegistration) -> None:
    _say(f"registered: {fit.summary()}")
    for i, (a, r) in enumerate(zip(fit.appliance_points, fit.residuals, strict=True)):
        _say(f"  point {i}: appliance ({a[0]:+.3f}, {a[1]:+.3f}, {a[2]:+.3f}) m, "
             f"residual {r * 1e3:.2f} mm")  # fmt: skip
    position = fit.world_T_appliance[:3, 3]
    _say(f"world_T_appliance position ({', '.join(f'{v:.4f}' for v in position)}) m")


def run(args: argparse.Namespace) -> int:
    from operator_ui import CellLayoutError
    from operator_ui.cell import cell_path, load
    from server.core.settings import get_settings
    from server.storage import StorageError, Store
    from server.storage.cell_store import CellStore

    settings = get_settings()
    try:
        cell = load(cell_path(args.cell or settings.cell))
        if args.points is not None:
            appliance_points, world_points = load_point_pairs(args.points)
        else:
            appliance_points, world_points = _jog(args, cell)
        fit = register_appliance(appliance_points, world_points)
    except (CellLayoutError, RegistrationError, DriverError) as e:
        logger.error("%s", e)
        return 2
    _report(fit)
    if args.dry_run:
        return 0
    try:
        store = Store.from_settings(settings)
        record = CellStore(store).save_registration(
            cell.name,
            fit.world_T_appliance,
            fit.appliance_points,
            fit.world_points,
            fit.residuals,
            args.note,
        )
        store.close()
    except StorageError as e:
        logger.error("%s", e)
        return 2
    _say(
        f"stored as registration {record.id} of cell {cell.name!r}; the console uses it next start"
    )
    return 0


__all__ = ["add_arguments", "load_point_pairs", "run"]
