"""The `atconsole` command line: serve the console, generate ATs, calibrate, run emulators."""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Callable
from dataclasses import dataclass

from drivers.arm import motoros_emulator
from drivers.glove import axis_studio_sender
from drivers.hand import modbus_emulator
from server.cli import (
    calibrate_camera,
    calibrate_cell,
    calibrate_fingers,
    calibrate_workspace,
    demos,
    generate,
    serve,
)

# `atconsole emulate <name> ...` -> the emulator's `main(argv) -> int`.
EMULATORS: dict[str, Callable[[list[str]], int]] = {
    "motoros": motoros_emulator.main,
    "dhand": modbus_emulator.main,
    "glove": axis_studio_sender.main,
}


@dataclass(frozen=True)
class Command:
    """One `atconsole` command: its words, its help, the function that adds its arguments to
    its parser and the one that runs it (`run(args) -> int`)."""

    words: tuple[str, ...]
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]


COMMANDS: tuple[Command, ...] = (
    Command(
        ("serve",),
        "run the operator console (web app + 3D scene)",
        serve.add_arguments,
        serve.run,
    ),
    Command(
        ("generate",),
        "generate Affordance Templates in PyBullet",
        generate.add_arguments,
        generate.run,
    ),
    Command(
        ("calibrate", "fingers"),
        "glove -> pulse lookup tables, with the operator",
        calibrate_fingers.add_arguments,
        calibrate_fingers.run,
    ),
    Command(
        ("calibrate", "camera"),
        "camera intrinsics from a checkerboard",
        calibrate_camera.add_arguments,
        calibrate_camera.run,
    ),
    Command(
        ("calibrate", "workspace"),
        "camera -> arm base transform from poses the operator holds",
        calibrate_workspace.add_arguments,
        calibrate_workspace.run,
    ),
    Command(
        ("calibrate", "cell"),
        "the appliance's pose in the cell from touched or typed points",
        calibrate_cell.add_arguments,
        calibrate_cell.run,
    ),
    Command(
        ("demos", "export"),
        "recorded demonstrations as a LeRobotDataset v3.0 folder",
        demos.add_arguments,
        demos.run,
    ),
)
GROUPS = {
    "calibrate": "calibrate the operator-to-robot mapping",
    "demos": "recorded demonstrations (teleoperation episodes)",
}


def _run_emulator(args: argparse.Namespace) -> int:
    return int(EMULATORS[args.name](args.rest))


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
        command.add_arguments(command_parser)
        command_parser.set_defaults(func=command.run)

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
