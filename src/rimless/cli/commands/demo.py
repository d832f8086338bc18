"""``rimless demo``: simulate a small Protocol-A-like campaign, analyse it, write the report."""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "demo"
HELP = "simulate lifted, sync, tripod and rough runs, analyse them and write the report"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rimless demo``."""
    parser.add_argument(
        "--out", default="rimless-demo", metavar="DIR", help="output directory (%(default)s)"
    )
    parser.add_argument("--force", action="store_true", help="replace existing outputs")


def run(args: argparse.Namespace) -> int:
    """Run the demo; print the summary table, the report's path and the time taken."""
    from rimless.analyze import default_jobs, print_summary, run_demo

    start = time.perf_counter()
    result = run_demo(
        args.out, force=args.force, n_jobs=min(4, default_jobs()), progress=sys.stderr.isatty()
    )
    print_summary(result)
    print(f"demo took {time.perf_counter() - start:.1f} s")
    return result.exit_code
