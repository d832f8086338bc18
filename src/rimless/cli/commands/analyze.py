"""``rimless analyze``: every detector on many recordings, metrics, one HTML report."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "analyze"
HELP = "run every detector on recordings, score them, write an HTML report, CSV and JSON"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rimless analyze``."""
    parser.add_argument(
        "inputs", nargs="+", metavar="FILES_OR_GLOBS", help="recordings, directories or globs"
    )
    parser.add_argument("-o", "--out", required=True, metavar="DIR", help="output directory")
    parser.add_argument(
        "--labels",
        action="append",
        default=[],
        metavar="FILE",
        help="contact labels CSV (time_s + one 0/1 column per wheel; docs/report.md), or a "
        "directory of <stem>.labels.csv; matched to recordings by stem; repeatable",
    )
    parser.add_argument("--png", action="store_true", help="also write a PNG of every figure")
    parser.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="worker processes (default: the CPUs available; 1: no pool)",
    )
    parser.add_argument(
        "--scheduler",
        default=None,
        metavar="tcp://HOST:PORT",
        help="run on this Dask distributed scheduler instead (workers must reach the files)",
    )
    parser.add_argument(
        "--params",
        action="append",
        default=[],
        metavar="FILE",
        help="rover parameter file (TOML; default: embedded SCOUT); repeat for a sweep",
    )
    parser.add_argument("--force", action="store_true", help="replace existing outputs")


def run(args: argparse.Namespace) -> int:
    """Analyse; exit 0 if at least one file was analysed, 1 if every file failed."""
    from rimless.analyze import (
        default_jobs,
        expand_inputs,
        make_jobs,
        params_html,
        print_summary,
        run_campaign,
    )
    from rimless.errors import RimlessError
    from rimless.params import load_params

    if args.jobs is not None and args.jobs < 1:
        raise RimlessError(f"--jobs: must be at least 1, got {args.jobs}")
    if args.scheduler is not None and "://" not in args.scheduler:
        raise RimlessError(f"--scheduler: expected tcp://HOST:PORT, got {args.scheduler!r}")
    params: list[str | None] = list(args.params) or [None]
    for p in params:
        load_params(p)  # a bad parameter file is a usage error, before any work
    paths = expand_inputs(args.inputs)
    jobs = make_jobs(
        paths,
        labels=[Path(x) for x in args.labels],
        params=[None if p is None else Path(p) for p in params],
    )
    from rimless.analyze import AnalyzeConfig

    result = run_campaign(
        jobs,
        args.out,
        config=AnalyzeConfig(png=args.png),
        n_jobs=args.jobs or default_jobs(),
        scheduler=args.scheduler,
        force=args.force,
        progress=sys.stderr.isatty(),
        appendices=[("parameters", "Parameters", params_html(params))],
        options={"command": ["rimless", "analyze", *sys.argv[2:]]},
    )
    print_summary(result)
    return result.exit_code
