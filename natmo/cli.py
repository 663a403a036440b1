"""The ``natmo`` command line.

Subcommands:
    natmo robot [--robot NAME|FILE] [--json]   load a robot and print its summary

Each sub-package adds its own subcommands: a module ``natmo.<pkg>.cli`` with a function
``register(subparsers)`` that adds parsers whose ``func(args) -> int`` runs the command.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from dataclasses import asdict

from natmo.errors import NatmoError

__all__ = ["main", "build_parser"]

# Sub-packages that add subcommands (module natmo.<pkg>.cli, function register(subparsers)).
_PLUGINS = ("natmo.primitives.cli", "natmo.planner.cli", "natmo.envs.cli", "natmo.bench.cli", "natmo.rl.cli")


def _cmd_robot(args: argparse.Namespace) -> int:
    from natmo.robot import Robot

    robot = Robot.load(args.robot)
    summary = robot.summary()
    if args.json:
        print(json.dumps(asdict(summary), indent=2))
    else:
        print(summary)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``natmo`` command."""
    parser = argparse.ArgumentParser(prog="natmo", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("robot", help="load a robot model and print its summary (mass, DOF, contact frames)")
    p.add_argument("--robot", default="hrp2", help="shipped robot name or path to a robot YAML file (default: hrp2)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.set_defaults(func=_cmd_robot)
    for name in _PLUGINS:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name is None or not name.startswith(exc.name):  # it exists, but an import inside fails
                raise
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code (2 for a natmo error, with its message)."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except NatmoError as exc:
        print(f"natmo: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
