"""`atconsole calibrate fingers`: build the glove -> pulse lookup tables with the operator.

The hand steps through each actuator's pulses; at every step the operator mimics the robot
finger and presses Enter (or, with `--hold S`, the step is recorded S seconds after it is
shown); the averaged glove postures become the tables, written as a lookup-table file
(docs: mapping/lut_file.py) with the coverage/consistency report printed.

The hand moves, so the command reads the data directory's motion latch first and refuses while
the e-stop or a fault is latched, and claims the arm and hand on that data directory
(server/safety/device_owner.py): it refuses while a console there teleoperates or calibrates.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from pathlib import Path

from drivers import build_driver, parse_driver_spec
from drivers.errors import DriverError
from mapping import finger_calibration as calib
from mapping import lut_file
from mapping.default_lut import DEFAULT_LUT_PATH
from server.calibration.finger_session import FingerCalibrationSession
from server.core.settings import Settings
from server.safety.device_owner import DeviceBusyError, DeviceOwner
from server.safety.latch import LATCH_FILE, LatchFile
from sim.hand_spec import ACTUATOR_NAMES

logger = logging.getLogger(__name__)
CLI_USER = "atconsole calibrate fingers"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--glove",
        default='{"type": "axis_studio", "port": 7004}',
        help="glove driver: a type name or a JSON config (default: Axis Studio on UDP 7004)",
    )
    parser.add_argument(
        "--hand", default="sim", help="hand driver: a type name or a JSON config (default: sim)"
    )
    parser.add_argument(
        "--actuators",
        default=",".join(ACTUATOR_NAMES),
        help="comma-separated actuators to calibrate (default: all 7, eq. 3 order)",
    )
    parser.add_argument("--flex-step", type=int, default=250, help="pulses between flexion steps")
    parser.add_argument("--thumb-step", type=int, default=125, help="pulses between thumb steps")
    parser.add_argument("--samples", type=int, default=10, help="glove frames averaged per step")
    parser.add_argument("--no-return", action="store_true", help="sweep up only (no repeat check)")
    parser.add_argument(
        "--hold", type=float, default=None, help="record each step S s after showing it (no Enter)"
    )
    parser.add_argument(
        "--base", default=str(DEFAULT_LUT_PATH), help="tables kept for actuators not calibrated"
    )
    parser.add_argument("--out", required=True, help="lookup-table file to write (JSON)")
    parser.add_argument(
        "--data-dir",
        default=None,
        help="the console's data directory, for its latch and device lock "
        "(default: ATCONSOLE_DATA_DIR or ./atconsole-data)",
    )


def _say(text: str) -> None:
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def _claim_devices(data_dir: Path) -> DeviceOwner | None:
    """The devices claimed on `data_dir` for this command, or None (the reason logged) while
    the data directory's latch is engaged or a console there uses the arm and hand."""
    latch = LatchFile(data_dir / LATCH_FILE).load()
    if latch.engaged:
        logger.error("refused: %s (re-arm in the console first)", latch.reason())
        return None
    data_dir.mkdir(parents=True, exist_ok=True)
    devices = DeviceOwner.in_data_dir(data_dir)
    try:
        devices.claim(CLI_USER)
    except DeviceBusyError as e:
        logger.error("refused: %s", e)
        return None
    return devices


def run(args: argparse.Namespace) -> int:
    data_dir = Path(args.data_dir) if args.data_dir else Settings().data_dir
    devices = _claim_devices(data_dir)
    if devices is None:
        return 3
    try:
        return _calibrate(args)
    finally:
        devices.release(CLI_USER)


def _calibrate(args: argparse.Namespace) -> int:
    actuators = [a.strip() for a in args.actuators.split(",") if a.strip()]
    try:
        plan = calib.sweep_plan(
            actuators, args.flex_step, args.thumb_step, not args.no_return, args.samples
        )
        base = lut_file.load(args.base)
        glove = build_driver("glove", parse_driver_spec(args.glove, "glove"))
        hand = build_driver("hand", parse_driver_spec(args.hand, "hand"))
    except (calib.FingerCalibrationError, lut_file.LutError, DriverError, OSError) as e:
        logger.error("%s", e)
        return 2
    with glove, hand:
        session = FingerCalibrationSession(hand, glove, plan, base)
        session.present()
        while not session.done:
            _say(session.prompt())
            if args.hold is not None:
                time.sleep(args.hold)
            elif input("  Enter = record, s = skip, q = quit: ").strip().lower() in ("s", "q"):
                session.skip()
                continue
            try:
                session.record()
            except DriverError as e:
                _say(f"  no glove data ({e}); step not recorded, try again")
        result = session.save(args.out)
    for issue in result.report.issues():
        _say(f"warning: {issue}")
    verdict = "ok" if result.report.ok else "finished with warnings"
    _say(f"{verdict}: tables written to {args.out}")
    return 0 if result.report.ok else 1
