"""Entry point of the ``rimless`` command.

Each sub-command lives in its own module under :mod:`rimless.cli.commands` and provides

- ``NAME``: the sub-command's name,
- ``HELP``: one line for ``rimless --help``,
- ``add_arguments(parser)``: its options,
- ``run(args) -> int``: the work; returns the exit code.

Modules are discovered, so adding a command is adding a file. Errors the user can cause are
:class:`rimless.errors.RimlessError`: they print one line on stderr and exit 2, no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence
from types import ModuleType

from rimless import __version__
from rimless.errors import RimlessError

__all__ = ["build_parser", "main"]

EXIT_USAGE = 2
EXIT_ERROR = 2


def _commands() -> list[ModuleType]:
    from rimless.cli import commands

    modules = []
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda i: i.name):
        if info.name.startswith("_"):
            continue
        modules.append(importlib.import_module(f"rimless.cli.commands.{info.name}"))
    return modules


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every discovered sub-command."""
    parser = argparse.ArgumentParser(
        prog="rimless",
        description="Foot-contact detection for rimless-wheel rovers from motor currents.",
    )
    parser.add_argument("--version", action="version", version=f"rimless {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for module in _commands():
        cmd = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(cmd)
        cmd.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns (and, as a script, exits with) the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "_run", None) is None:
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    try:
        code = int(args._run(args))
    except RimlessError as exc:
        print(f"rimless {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_ERROR
    except KeyboardInterrupt:
        print(f"rimless {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    return code


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
