"""The `atconsole` command line: serve the console, generate ATs, calibrate, run emulators."""

from __future__ import annotations

import argparse
import importlib
import logging
import sys
from dataclasses import dataclass

# `atconsole emulate <name> ...` -> module whose `main(argv) -> int` runs that emulator.
EMULATORS: dict[str, str] = {
    "motoros": "drivers.arm.motoros_emulator",
    "dhand": "drivers.hand.modbus_emulator",
    "glove": "drivers.glove.axis_studio_sender",
}


@dataclass(frozen=True)
class Command:
    """One `atconsole` command: its words, its help and the module (imported only when the
    parser is built) whose `add_arguments(parser)` and `run(args) -> int` implement it."""

    words: tuple[str, ...]
    help: str
    module: str


COMMANDS: tuple[Command, ...] = (
    Command(("serve",), "run the operator console (web app + 3D scene)", "server.cli.serve"),
    Command(("generate",), "generate Affordance Templates in PyBullet", "server.cli.generate"),
    Command(
        ("calibrate", "fingers"),
        "glove -> pulse lookup tables, with the operator",
        "server.cli.calibrate_fingers",
    ),
    Command(
        ("calibrate", "camera"),
        "camera intrinsics from a checkerboard",
        "server.cli.calibrate_camera",
    ),
    Command(
        ("calibrate", "workspace"),
        "camera -> arm base transform from poses the operator holds",
        "server.cli.calibrate_workspace",
    ),
    Command(
        ("calibrate", "cell"),
        "the appliance's pose in the cell from touched or typed points",
        "server.cli.calibrate_cell",
    ),
    Command(
        ("demos", "export"),
        "recorded demonstrations as a LeRobotDataset v3.0 folder",
        "server.cli.demos",
    ),
)
GROUPS = {
    "calibrate": "calibrate the operator-to-robot mapping",
    "demos": "recorded demonstrations (teleoperation episodes)",
}


def _run_emulator(args: argparse.Namespace) -> int:
    module = importlib.import_module(EMULATORS[args.name])
    return int(module.main(args.rest))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="atconsole", description=__doc__)
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    sub = parser.add_subparsers(dest="command", required=True)
    groups: dict[str, argparse._SubParsersAction] = {}
    for command in COMMANDS:
        parent = sub
        if len(command.words) == 2:
            group_word = command.words[0]
            if group_word not in groups:
                group = sub.add_parser(group_word, help=GROUPS[group_word])
                groups[group_word] = group.add_subparsers(dest="target", required=True)
            parent = groups[group_word]
        command_parser = parent.add_parser(command.words[-1], help=command.help)
        module = importlib.import_module(command.module)
        module.add_arguments(command_parser)
        command_parser.set_defaults(func=module.run)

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
