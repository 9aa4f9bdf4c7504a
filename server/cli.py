"""The `atconsole` command line: serve the console, generate ATs, run protocol emulators."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys

# `atconsole emulate <name> ...` -> module whose `main(argv) -> int` runs that emulator.
EMULATORS: dict[str, str] = {
    "motoros": "drivers.arm.motoros_emulator",
    "dhand": "drivers.hand.modbus_emulator",
    "glove": "drivers.glove.axis_studio_sender",
}


def _run_emulator(args: argparse.Namespace) -> int:
    module = importlib.import_module(EMULATORS[args.name])
    return int(module.main(args.rest))


def _run_generate(args: argparse.Namespace) -> int:
    from server.generate_command import run_generate

    return run_generate(args)


def _run_calibrate_fingers(args: argparse.Namespace) -> int:
    from server.calibrate_fingers_command import run_calibrate_fingers

    return run_calibrate_fingers(args)


def _run_serve(args: argparse.Namespace) -> int:
    from server.serve_command import run_serve

    return run_serve(args)


def _run_calibrate_camera(args: argparse.Namespace) -> int:
    from server.calibrate_camera_command import run_calibrate_camera

    return run_calibrate_camera(args)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="atconsole", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)

    from server.calibrate_camera_command import add_calibrate_camera_arguments
    from server.calibrate_fingers_command import add_calibrate_fingers_arguments
    from server.generate_command import add_generate_arguments
    from server.serve_command import add_serve_arguments

    serve = sub.add_parser("serve", help="run the operator console (web app + 3D scene)")
    add_serve_arguments(serve)
    serve.set_defaults(func=_run_serve)

    gen = sub.add_parser("generate", help="generate Affordance Templates in PyBullet")
    add_generate_arguments(gen)
    gen.set_defaults(func=_run_generate)

    calibrate = sub.add_parser("calibrate", help="calibrate the operator-to-robot mapping")
    targets = calibrate.add_subparsers(dest="target", required=True)
    fingers = targets.add_parser("fingers", help="glove -> pulse lookup tables, with the operator")
    add_calibrate_fingers_arguments(fingers)
    fingers.set_defaults(func=_run_calibrate_fingers)

    camera = targets.add_parser("camera", help="camera intrinsics from a checkerboard")
    add_calibrate_camera_arguments(camera)
    camera.set_defaults(func=_run_calibrate_camera)

    emu = sub.add_parser("emulate", help="run a device protocol emulator")
    emu.add_argument("name", choices=sorted(EMULATORS))
    emu.add_argument(
        "rest", nargs=argparse.REMAINDER, help="arguments of the emulator (see its --help)"
    )
    emu.set_defaults(func=_run_emulator)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(
        level=logging.DEBUG if args.verbose else logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
    )
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
