"""The ``natmo`` command line.

Subcommands:
    natmo robot [--robot NAME|FILE] [--json]   load a robot and print its summary

Each sub-package adds its own subcommands: a module ``natmo.<pkg>.cli`` with a function
``register(subparsers)`` that adds parsers whose ``func(args) -> int`` runs the command.

Errors: every natmo error, file-system error or unexpected exception ends the command with one
line on stderr (``natmo: error: ...``) and exit status 2; Ctrl-C with ``natmo: interrupted`` and
exit status 130; SIGTERM (a job scheduler, ``timeout``) is unwound the same way and ends with
``natmo: terminated`` and exit status 143. ``NATMO_TRACEBACK=1`` prints the full traceback of an unexpected exception.
Arguments are checked with :mod:`natmo.checks` before any work starts.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from dataclasses import asdict

from natmo.errors import NatmoError
from natmo.io import json_bytes
from natmo.parallel import Terminated, sigterm_as_interrupt

__all__ = ["main", "build_parser"]

# Sub-packages that add subcommands (module natmo.<pkg>.cli, function register(subparsers)).
_PLUGINS = ("natmo.primitives.cli", "natmo.planner.cli", "natmo.envs.cli", "natmo.bench.cli", "natmo.rl.cli")


def _cmd_robot(args: argparse.Namespace) -> int:
    from natmo.robot import Robot

    robot = Robot.load(args.robot)
    summary = robot.summary()
    if args.json:
        print(json_bytes(asdict(summary), indent=2).decode())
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


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code.

    0 on success, the command's own status (1: e.g. a plan that fails in physics), 2 for any
    error (one line on stderr: ``natmo: error: ...``), 130 for an interrupt (Ctrl-C), 143 for
    SIGTERM (handled as an interrupt: workers stopped, half-written results removed).
    """
    try:
        with sigterm_as_interrupt():
            args = build_parser().parse_args(argv)
            return args.func(args)
    except Terminated:
        print("natmo: terminated", file=sys.stderr)
        return 143
    except KeyboardInterrupt:
        print("natmo: interrupted", file=sys.stderr)
        return 130
    except NatmoError as exc:
        print(f"natmo: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written, a full disk...
        print(f"natmo: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except Exception as exc:  # noqa: BLE001 -- a bug: one line, the traceback on request
        if os.environ.get("NATMO_TRACEBACK"):
            raise
        print(
            f"natmo: error: unexpected {type(exc).__name__}: {_one_line(exc)} (NATMO_TRACEBACK=1 shows the traceback)",
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
