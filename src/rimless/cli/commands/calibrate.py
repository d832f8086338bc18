"""``rimless calibrate``: current scale, offset, friction and angle references from recordings."""

from __future__ import annotations

import argparse
from pathlib import Path

from rimless.errors import RimlessError

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "calibrate"
HELP = "fit current gain, offset, friction and angle references from unlabelled recordings"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rimless calibrate``."""
    parser.add_argument(
        "recordings", nargs="+", metavar="REC", help="free-spin and/or driving runs"
    )
    parser.add_argument("-o", "--output", required=True, metavar="FILE", help="calibration TOML")
    parser.add_argument("--params", metavar="FILE", help="rover parameter TOML (default: SCOUT)")
    parser.add_argument("--variant", choices=("physical", "thesis"), default="physical")
    parser.add_argument("--force", action="store_true", help="overwrite FILE")


def run(args: argparse.Namespace) -> int:
    """Fit, write, print the fit quality per wheel."""
    from rimless.detect import calibrate, save_calibration
    from rimless.params import load_params

    try:
        from rimless.io import read_recording
    except ImportError as exc:  # pragma: no cover
        raise RimlessError(f"rimless.io is not available: {exc}") from None
    out = Path(args.output)
    if out.exists() and not args.force:
        raise RimlessError(f"{out}: exists; pass --force to overwrite it")
    params = load_params(args.params)
    recordings = [read_recording(p) for p in args.recordings]
    result = calibrate(recordings, params=params, variant=args.variant)
    save_calibration(out, result.calibration, force=args.force)
    for line in result.summary_lines():
        print(line)
    print(f"wrote {out}")
    return 0
