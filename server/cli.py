"""The `atconsole` command line: serve the console, generate ATs, calibrate, run emulators."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from collections.abc import Callable

# `atconsole emulate <name> ...` -> module whose `main(argv) -> int` runs that emulator.
EMULATORS: dict[str, str] = {
    "motoros": "drivers.arm.motoros_emulator",
    "dhand": "drivers.hand.modbus_emulator",
    "glove": "drivers.glove.axis_studio_sender",
}

# (words, help, module, name): `module` has add_<name>_arguments(parser) and run_<name>(args).
COMMANDS: tuple[tuple[tuple[str, ...], str, str, str], ...] = (
    (("serve",), "run the operator console (web app + 3D scene)", "serve_command", "serve"),
    (("generate",), "generate Affordance Templates in PyBullet", "generate_command", "generate"),
    (
        ("calibrate", "fingers"),
        "glove -> pulse lookup tables, with the operator",
        "calibrate_fingers_command",
        "calibrate_fingers",
    ),
    (
        ("calibrate", "camera"),
        "camera intrinsics from a checkerboard",
        "calibrate_camera_command",
        "calibrate_camera",
    ),
    (
        ("calibrate", "workspace"),
        "camera -> arm base transform from poses the operator holds",
        "calibrate_workspace_command",
        "calibrate_workspace",
    ),
    (
        ("calibrate", "cell"),
        "the appliance's pose in the cell from touched or typed points",
        "calibrate_cell_command",
        "calibrate_cell",
    ),
    (
        ("demos", "export"),
        "recorded demonstrations as a LeRobotDataset v3.0 folder",
        "demos_command",
        "demos_export",
    ),
)
GROUPS = {
    "calibrate": "calibrate the operator-to-robot mapping",
    "demos": "recorded demonstrations (teleoperation episodes)",
}


def _run_emulator(args: argparse.Namespace) -> int:
    module = importlib.import_module(EMULATORS[args.name])
    return int(module.main(args.rest))


def _runner(module: object, name: str) -> Callable[[argparse.Namespace], int]:
    return lambda args: int(getattr(module, f"run_{name}")(args))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="atconsole", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for words, help_text, module_name, name in COMMANDS:
        parent = sub
        if len(words) == 2:
            if words[0] not in groups:
                group = sub.add_parser(words[0], help=GROUPS[words[0]])
                groups[words[0]] = group.add_subparsers(dest="target", required=True)
            parent = groups[words[0]]
        command = parent.add_parser(words[-1], help=help_text)
        module = importlib.import_module(f"server.{module_name}")
        getattr(module, f"add_{name}_arguments")(command)
        command.set_defaults(func=_runner(module, name))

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
