"""``rimless simulate``: MuJoCo recordings with ground-truth contact (one case, or a suite)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from rimless.errors import OutputExistsError, RimlessError

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "simulate"
HELP = "simulate a rimless wheel or the rover in MuJoCo (recordings with ground-truth contact)"

# kept in sync with rimless.sim.CASES / SUITES / COMMANDS (not imported here, so --help needs
# no mujoco)
_CASES = (
    "wheel-free-spin",
    "wheel-flat",
    "wheel-fixed-height",
    "wheel-crevice",
    "wheel-rough",
    "rover-lifted",
    "rover-bench",
    "rover-sync",
    "rover-tripod",
    "rover-rough",
)
_SUITES = ("protocol-a", "benchmark", "generalization")
_COMMANDS = ("constant", "operator")


def _terrain(value: str) -> str | int:
    if value in ("flat", "rough"):
        return value
    try:
        return int(value)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"must be 'flat', 'rough' or an integer seed, got {value!r}"
        ) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rimless simulate``."""
    parser.add_argument(
        "case", nargs="?", choices=_CASES, metavar="CASE", help=f"one of {', '.join(_CASES)}"
    )
    parser.add_argument(
        "--suite", choices=_SUITES, help="simulate a named suite into the -o directory"
    )
    parser.add_argument("--gait", choices=("sync", "tripod"), default=None, help="rover gait")
    parser.add_argument(
        "--commands",
        choices=_COMMANDS,
        default=None,
        help="the velocity commands: the constant --speed, or an operator's at random (speed"
        " changes, stops, reversing, turns; default operator for rover-rough, else constant)",
    )
    parser.add_argument(
        "--speed",
        type=float,
        default=2.0,
        metavar="RAD_S",
        help="wheel velocity command, rad/s (default 2)",
    )
    parser.add_argument(
        "--duration", type=float, default=10.0, metavar="S", help="duration, s (default 10)"
    )
    parser.add_argument(
        "--terrain",
        type=_terrain,
        default=None,
        metavar="flat|rough|SEED",
        help="ground (default per case)",
    )
    parser.add_argument(
        "--slope",
        type=float,
        default=0.0,
        metavar="RAD",
        help="ground inclination along the driving direction, rad, positive uphill (default 0)",
    )
    parser.add_argument("--seed", type=int, default=0, metavar="N", help="random seed (default 0)")
    parser.add_argument(
        "--current-gain",
        type=float,
        default=1.0,
        metavar="G",
        help="reported current scale (default 1)",
    )
    parser.add_argument(
        "--rate",
        type=float,
        default=None,
        metavar="HZ",
        help="the motion controllers' sample rate, Hz (default 100, the thesis's)",
    )
    parser.add_argument(
        "--params", metavar="FILE", default=None, help="parameter file (TOML); default SCOUT"
    )
    parser.add_argument(
        "--video", metavar="FILE", default=None, help="also render an animated GIF of the case"
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="FILE",
        required=True,
        help="recording file (.h5, .csv, .mcap); a directory with --suite",
    )
    parser.add_argument("--force", action="store_true", help="overwrite existing outputs")


def run(args: argparse.Namespace) -> int:
    """Simulate and write."""
    from rimless.params import load_params

    params = load_params(args.params) if args.params else None
    integration = None
    if args.rate is not None:
        from rimless.sim.config import Integration

        integration = Integration.at_rate(args.rate)
    if args.suite is not None:
        if args.case is not None:
            raise RimlessError("give a CASE or --suite, not both")
        from rimless.sim import run_suite

        start = time.perf_counter()
        paths = run_suite(
            args.suite, args.output, force=args.force, params=params, integration=integration
        )
        print(
            f"wrote {len(paths)} recordings to {args.output} ({time.perf_counter() - start:.1f} s)"
        )
        return 0
    if args.case is None:
        raise RimlessError("give a CASE (or --suite NAME)")
    from rimless.io import write_recording
    from rimless.sim import simulate

    out = Path(args.output)
    for path in (out, Path(args.video) if args.video else None):
        if path is not None and path.exists() and not args.force:
            raise OutputExistsError(f"{path}: exists (use --force to overwrite)")
    kwargs = {
        "gait": args.gait,
        "commands": args.commands,
        "speed_rad_s": args.speed,
        "duration_s": args.duration,
        "terrain": args.terrain,
        "slope_rad": args.slope,
        "seed": args.seed,
        "current_gain": args.current_gain,
        "params": params,
        "integration": integration,
    }
    start = time.perf_counter()
    if args.video:
        from rimless.sim.video import simulate_with_video

        rec = simulate_with_video(args.video, args.case, force=args.force, **kwargs)
    else:
        rec = simulate(args.case, **kwargs)
    elapsed = time.perf_counter() - start
    write_recording(out, rec, force=args.force)
    print(
        f"wrote {out}: {args.case}, {len(rec)} samples, {rec.duration_s:.1f} s simulated"
        f" in {elapsed:.2f} s",
        file=sys.stdout,
    )
    return 0
