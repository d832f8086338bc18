"""``rimless bench``: detection quality, throughput, scaling, onboard tick time, simulator speed.

Prints a table (machine, versions, date, every figure, each target with pass/fail) and writes
the same as JSON with ``--json FILE``. Benchmarks report; they never fail on speed: the exit
code is 0 whatever the targets say, 1 only if a section crashed.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "bench"
HELP = "benchmark detection quality, throughput, scaling, onboard tick time and the simulator"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rimless bench``."""
    parser.add_argument(
        "--quick",
        action="store_true",
        help="a first look in under two minutes: fewer and shorter recordings, shorter scaling",
    )
    parser.add_argument("--json", type=Path, metavar="FILE", help="also write the report as JSON")
    parser.add_argument("--force", action="store_true", help="overwrite an existing --json FILE")
    parser.add_argument(
        "--only",
        action="append",
        metavar="SECTION",
        help="run only this section (quality, generalization, robustness, throughput, scaling, "
        "onboard, simulator); repeatable",
    )


def run(args: argparse.Namespace) -> int:
    """Run the benchmark, print its tables, write the JSON if asked."""
    from rimless.errors import OutputExistsError, RimlessError

    try:
        from rich.console import Console
    except ImportError:
        raise RimlessError(
            "bench needs the 'report' extra (rich): pip install 'rimless[report]'"
        ) from None

    from rimless.bench import SECTIONS, render_report, run_bench
    from rimless.bench.render import WIDTH
    from rimless.io import atomic_write

    json_path: Path | None = args.json
    if json_path is not None:  # refuse before spending minutes, not after
        if json_path.exists() and not args.force:
            raise OutputExistsError(f"{json_path}: exists; pass --force to overwrite it")
        if not json_path.parent.is_dir():
            raise RimlessError(f"{json_path}: the directory {json_path.parent} does not exist")
    only = tuple(args.only) if args.only else None
    if only is not None:
        unknown = sorted(set(only) - set(SECTIONS))
        if unknown:
            raise RimlessError(f"--only: unknown section(s) {unknown} (known: {list(SECTIONS)})")
    err = Console(stderr=True)

    def progress(message: str) -> None:
        err.print(f"[dim]bench:[/dim] {message}", highlight=False)

    command = " ".join(["rimless", *sys.argv[1:]]) if sys.argv else "rimless bench"
    report = run_bench(quick=args.quick, sections=only, progress=progress, command=command)
    data = report.to_dict()
    console = Console() if sys.stdout.isatty() else Console(width=WIDTH)
    render_report(data, console=console)
    if json_path is not None:
        with atomic_write(json_path, force=args.force) as tmp:
            report.write_json(tmp)
        progress(f"wrote {json_path}")
    return 1 if any(s.failed for s in report.sections.values()) else 0
