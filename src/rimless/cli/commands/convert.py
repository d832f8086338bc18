"""``rimless convert IN -o OUT``: between canonical HDF5, foreign HDF5, CSV and rosbag2."""

from __future__ import annotations

import argparse
from pathlib import Path

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "convert"
HELP = "convert a recording between HDF5 (any layout, with --mapping), CSV and rosbag2"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rimless convert``."""
    from rimless.io import FORMATS

    parser.add_argument("input", type=Path, help="HDF5 file, CSV file or rosbag2 bag")
    parser.add_argument("-o", "--output", type=Path, required=True, help="output path")
    parser.add_argument("--mapping", type=Path, help="mapping TOML for a non-canonical layout")
    parser.add_argument(
        "--format",
        choices=FORMATS,
        help="output format (default: from the suffix: .h5 .csv .mcap .db3)",
    )
    parser.add_argument("--force", action="store_true", help="overwrite an existing output")
    parser.add_argument(
        "--regularize",
        action="store_true",
        help="resample onto the nominal grid (valid mask for filled samples) and split at "
        "long gaps; several segments are written as OUT-001.suffix, OUT-002.suffix, ...",
    )
    parser.add_argument(
        "--max-gap-s",
        type=float,
        default=None,
        help="with --regularize: split at time steps longer than this (default 10 periods)",
    )


def run(args: argparse.Namespace) -> int:
    """Read the input, optionally regularize, write the output(s)."""
    from rimless.errors import OutputExistsError, RimlessError
    from rimless.io import detect_format, read_recording, regularize, write_recording

    try:
        fmt = detect_format(args.output, format=args.format)
    except RimlessError as exc:
        raise RimlessError(f"{exc}, or pass --format") from None
    if args.output.exists() and not args.force:
        raise OutputExistsError(f"{args.output}: exists; pass --force to overwrite it")
    rec = read_recording(args.input, mapping=args.mapping)
    outputs = [(args.output, rec)]
    if args.regularize:
        segments = regularize(rec, max_gap_s=args.max_gap_s)
        if len(segments) > 1:
            out: Path = args.output
            outputs = [
                (out.with_name(f"{out.stem}-{i + 1:03d}{out.suffix}"), seg)
                for i, seg in enumerate(segments)
            ]
        else:
            outputs = [(args.output, segments[0])]
    for path, segment in outputs:
        write_recording(path, segment, force=args.force, format=fmt)
        print(
            f"wrote {path}: {len(segment)} samples, {segment.duration_s:.3f} s, "
            f"motors {', '.join(segment.motor_ids)}"
        )
    return 0
