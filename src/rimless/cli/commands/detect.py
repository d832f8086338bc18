"""``rimless detect``: foot contacts of a recording, written in the canonical layout."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from rimless.errors import RimlessError

if TYPE_CHECKING:
    from rimless._typing import UInt8Array

__all__ = ["HELP", "NAME", "add_arguments", "run"]

NAME = "detect"
HELP = "detect foot contacts in a recording (default method: ours)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``rimless detect``."""
    parser.add_argument("recording", metavar="REC", help="recording (.h5, .csv, .mcap, rosbag2)")
    parser.add_argument(
        "--method",
        choices=("ours", "static", "calculated"),
        default="ours",
        help="detector (default: ours)",
    )
    parser.add_argument(
        "--online",
        action="store_true",
        help="what the onboard node would publish, delay included",
    )
    parser.add_argument(
        "--calibration", metavar="FILE", help="calibration TOML (rimless calibrate)"
    )
    parser.add_argument("--params", metavar="FILE", help="rover parameter TOML (default: SCOUT)")
    parser.add_argument(
        "--variant",
        choices=("physical", "thesis"),
        default="physical",
        help="model variant for the thesis detectors",
    )
    parser.add_argument("-o", "--output", required=True, metavar="OUT", help=".h5, .csv or .mcap")
    parser.add_argument("--force", action="store_true", help="overwrite OUT")


def run(args: argparse.Namespace) -> int:
    """Detect, write, print a per-wheel summary."""
    from rimless.detect import detect, load_calibration
    from rimless.evaluate import evaluate
    from rimless.params import load_params

    try:
        from rimless.io import detect_format, long_gap_note, read_recording, write_contacts
    except ImportError as exc:  # pragma: no cover - io is part of the package
        raise RimlessError(f"rimless.io is not available: {exc}") from None
    out = Path(args.output)
    detect_format(out)  # an output it cannot write fails before the detection runs
    if out.exists() and not args.force:
        raise RimlessError(f"{out}: exists; pass --force to overwrite it")
    params = load_params(args.params)
    calibration = load_calibration(args.calibration) if args.calibration else None
    recording = read_recording(args.recording)
    note = long_gap_note(recording)
    if note is not None:
        print(f"{recording.source}: warning: {note}", file=sys.stderr)
    result = detect(
        recording,
        method=args.method,
        online=args.online,
        params=params,
        calibration=calibration,
        variant=args.variant,
    )
    write_contacts(
        out,
        time_s=result.time_s,
        contact=dict(result.contact),
        probability=dict(result.probability),
        attrs={
            "method": result.method,
            "online": result.online,
            "delay_samples": result.delay_samples,
            "source": recording.source,
        },
        force=args.force,
    )
    truth = recording.ground_truth_contact
    ev = None
    if truth:
        ev = evaluate(
            {k: v for k, v in truth.items() if k in result.contact},
            result.contact,
            sample_rate_hz=recording.sample_rate_hz,
            observable={k: recording.observable(k) for k in recording.motor_ids},
        )
    mode = "online" if args.online else "offline"
    print(
        f"{recording.source}: method {result.method} ({mode}, delay {result.delay_samples} samples)"
    )
    # ours: the share of each wheel's decisions its warm-up (a prior), gait-phase map and
    # state machine published
    shares = {mid: _layer_shares(result.traces[mid].layer) for mid in result.contact}
    header = f"{'wheel':>5} {'contact':>8}"
    if any(v is not None for v in shares.values()):
        header += f" {'warm-up':>7} {'map':>5} {'machine':>7}"
    if ev is not None:
        header += f" {'acc':>6} {'F1':>6} {'td_rec':>6} {'td_false':>8} {'lat_ms':>6}"
    print(header)
    for mid in sorted(result.contact):
        line = f"{mid:>5} {float(result.contact[mid].mean()):8.3f}"
        share = shares[mid]
        if share is not None:
            line += f" {share[0]:7.3f} {share[1]:5.3f} {share[2]:7.3f}"
        if ev is not None and mid in ev.per_wheel:
            m = ev.per_wheel[mid]
            line += (
                f" {m.accuracy:6.3f} {m.f1:6.3f} {m.touchdown_recall:6.2f} "
                f"{m.touchdowns_false:8d} {m.latency_ms_median:6.0f}"
            )
        print(line)
    if ev is not None:
        p = ev.pooled
        pad = " " * 22 if any(v is not None for v in shares.values()) else ""
        print(
            f"{'all':>5} {'':8}{pad} {p.accuracy:6.3f} {p.f1:6.3f} {p.touchdown_recall:6.2f} "
            f"{p.touchdowns_false:8d} {p.latency_ms_median:6.0f}"
        )
    return 0


def _layer_shares(layer: UInt8Array | None) -> tuple[float, float, float] | None:
    """The shares of the warm-up, the map and the state machine (the offline edge refinement
    counted with the map, whose edges it moves) among ours' published decisions."""
    if layer is None:
        return None
    import numpy as np

    from rimless.detect.result import LAYER_EDGES, LAYER_MACHINE, LAYER_MAP, LAYER_WARM_UP

    counts = np.bincount(layer, minlength=LAYER_EDGES + 1)
    published = counts[[LAYER_WARM_UP, LAYER_MAP, LAYER_MACHINE, LAYER_EDGES]]
    total = max(int(published.sum()), 1)
    warm, by_map, machine, edges = (float(c) / total for c in published)
    return warm, by_map + edges, machine
