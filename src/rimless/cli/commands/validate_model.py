"""``rimless validate-model``: the thesis's model-validation program (fig. 5.1-5.3)."""

from __future__ import annotations

import argparse

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "validate-model"
HELP = (
    "torques and currents for constant speed and sine acceleration, thesis detectors (fig. 5.1-5.3)"
)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``rimless validate-model``."""
    from rimless.model import VARIANTS

    parser.add_argument(
        "-o", "--out", default="rimless-model-validation", metavar="DIR", help="output directory"
    )
    parser.add_argument(
        "--variant",
        choices=(*VARIANTS, "both"),
        default="both",
        help="model variant (default: %(default)s)",
    )
    parser.add_argument("--params", default=None, metavar="FILE", help="rover parameter file")
    parser.add_argument("--no-png", action="store_true", help="do not write PNGs")
    parser.add_argument("--force", action="store_true", help="replace existing outputs")


def run(args: argparse.Namespace) -> int:
    """Write ``DIR/model-validation.html`` (and PNGs); print its path."""
    from rimless.analyze import write_model_validation
    from rimless.model import VARIANTS

    variants = list(VARIANTS) if args.variant == "both" else [args.variant]
    path = write_model_validation(
        args.out,
        variants=variants,
        params_path=args.params,
        png=not args.no_png,
        force=args.force,
    )
    print(f"report: {path}")
    return 0
