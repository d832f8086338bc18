"""How well can contact be told at all on the benchmark suite? A supervised, hindsight ceiling.

Issue 4 asks our detector, causal and unsupervised, for accuracy and F1 >= 0.97 on the driving
cases of the simulator's benchmark suite. This script measures what a detector given far more
than ours gets reaches on the same recordings, scored the same way
(:class:`rimless.bench.quality.Pooled`: :func:`rimless.evaluate.evaluate` where the drive is
on, pooled over the driving runs and wheels, at current gain 1 and 0.1):

``map``
    the truth's own gait-phase map: per wheel and run, the contact fraction of the ground truth
    in each of 96 bins of the spoke period (the encoder angle), thresholded at 1/2. The best any
    detector that decides from the angle alone can do, knowing the answer.
``current``
    a gradient-boosted tree classifier (LightGBM) trained on the ground truth of the other runs
    (leave one run out, both gains of a run held out together), on the direction-normalised
    current ``sgn(w) I`` of the wheel scaled by its own hindsight percentiles (5th to 95th),
    from 120 samples before to 120 after the sample (31 lags around it, 12 far lags, moving
    mean, max, min over 31 and 101 samples), the wheel speed and its change, and the median of
    the other wheels' scaled currents. It sees the future (with ``--causal``: only samples up to
    its own; the scaling is the whole run's either way) and has been taught on labels.
``map+current``
    the same classifier given the truth map of the held-out run as well (at the sample's bin
    and at 2, 4 and 8 bins either side).

``--speed`` adds ``speed``, ``current+speed`` and ``map+current+speed``: the classifier given
the wheel's speed error (:func:`speed_deviation`: against the velocity command where the
recording has one, as the simulator's do, else against the speed's own moving mean; the same
lags and windows as the current), which a sensor's current gain does not touch.

``map+current`` is a ceiling for detectors that use the wheel's current and angle: it knows
where in the spoke period this very run touches down, sees 1.2 s ahead, and learnt from labels
what the current looks like around a contact. Where it stays below a target, the recordings do
not carry the information the target asks for (a foot touching while the other wheels carry
the load, for instance, leaves the motor current unchanged).

It needs LightGBM, which rimless does not otherwise use: ``pip install -e '.[ceiling]'``.
Run::

    python benchmarks/ceiling.py                  # whole suite: about 4 minutes on 2 cores
    python benchmarks/ceiling.py --causal         # the classifier sees no later sample
    python benchmarks/ceiling.py --causal --speed # and classifiers given the speed as well
    python benchmarks/ceiling.py --runs 4 --json ceiling.json
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d, uniform_filter1d

from rimless.bench.quality import CURRENT_GAINS, DRIVING_CASES, SUITE, Pooled, simulate_runs
from rimless.bench.report import json_ready
from rimless.errors import RimlessError
from rimless.evaluate import truth_phase_map
from rimless.io.atomic import atomic_write, check_writable
from rimless.recording import Recording

MAP_BINS = 96
"""Bins of the spoke period in the truth map (the gait-phase map of ``ours`` has 96 as well)."""
MAP_NEIGHBOURS = (-8, -4, -2, 2, 4, 8)
"""Bins either side of the sample's at which the classifier sees the truth map as well."""
NEAR_LAGS = 15
"""Samples either side of the sample given to the classifier one by one."""
FAR_LAGS = (20, 30, 45, 60, 90, 120)
"""Further lags (samples), before and after."""
WINDOWS = (31, 101)
"""Moving mean, max and min over these many samples, centred (``--causal``: ending at the
sample)."""
VARIANTS = ("map", "current", "map+current")
SPEED_VARIANTS = ("speed", "current+speed", "map+current+speed")
"""The variants ``--speed`` adds: the classifier given the speed deviation as well."""
SPEED_WINDOW = 63
"""Samples of the moving mean the speed error is taken against where a recording has no
velocity command (about a spoke period of a three-spoke wheel at 3 rad/s)."""
TREES = 200
"""Boosting rounds (LightGBM, 31 leaves, learning rate 0.1)."""


def scaled_current(rec: Recording, motor_id: str) -> np.ndarray:
    """``sgn(w) I`` of one wheel, less its median, over its 5th-95th percentile range."""
    trace = rec.motors[motor_id]
    x = np.sign(trace.velocity_rad_s) * trace.current_a
    obs = rec.observable(motor_id)
    if not obs.any():
        return np.zeros_like(x)
    spread = float(np.percentile(x[obs], 95) - np.percentile(x[obs], 5))
    return (x - float(np.median(x[obs]))) / max(spread, 1e-12)


def _shifted(x: np.ndarray, lags: Sequence[int]) -> np.ndarray:
    """Columns ``x[k + lag]``, the ends repeating the first or last sample."""
    pad = max(abs(v) for v in lags)
    xp = np.pad(x, pad, mode="edge")
    return np.stack([xp[pad + v : pad + v + x.size] for v in lags], axis=1)


def speed_deviation(rec: Recording, motor_id: str, *, causal: bool = False) -> np.ndarray:
    """``sgn(w) (w - w_ref)`` of one wheel over its median speed.

    ``w_ref`` is the velocity command where the recording has one (``velocity_command``), else
    the mean speed over ``SPEED_WINDOW`` samples, centred (``causal``: ending at the sample).
    """
    trace = rec.motors[motor_id]
    w = np.asarray(trace.velocity_rad_s, dtype=np.float64)
    obs = rec.observable(motor_id)
    if trace.velocity_command_rad_s is not None:
        reference = np.asarray(trace.velocity_command_rad_s, dtype=np.float64)
    else:
        o = (SPEED_WINDOW - 1) // 2 if causal else 0
        reference = uniform_filter1d(w, SPEED_WINDOW, origin=o)
    scale = float(np.median(np.abs(w[obs]))) if obs.any() else 1.0
    return np.sign(w) * (w - reference) / max(scale, 1e-12)


def _signal_columns(x: np.ndarray, *, causal: bool) -> list[np.ndarray]:
    """Lags of ``x`` and its moving mean, max and min (:data:`NEAR_LAGS`, :data:`FAR_LAGS`,
    :data:`WINDOWS`; ``causal``: none after the sample)."""
    lags = [*range(-NEAR_LAGS, NEAR_LAGS + 1), *FAR_LAGS, *(-v for v in FAR_LAGS)]
    if causal:
        lags = [v for v in lags if v <= 0]
    columns = [_shifted(x, lags)]
    for w in WINDOWS:
        o = (w - 1) // 2 if causal else 0  # the window ends at the sample, or is centred on it
        columns += [
            uniform_filter1d(x, w, origin=o),
            maximum_filter1d(x, w, origin=o),
            minimum_filter1d(x, w, origin=o),
        ]
    return columns


def wheel_features(
    rec: Recording,
    motor_id: str,
    spoke_count: int,
    scaled: Mapping[str, np.ndarray],
    *,
    causal: bool = False,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Current, speed and truth-map features of one wheel, one row per sample.

    ``causal``: the current and speed features hold no later sample (lags <= 0, trailing
    windows, a backward difference of the speed); the scaling and the truth map are the whole
    run's.
    """
    x = scaled[motor_id]
    trace = rec.motors[motor_id]
    obs = rec.observable(motor_id)
    speed = np.abs(trace.velocity_rad_s)
    speed = speed / max(float(np.median(speed[obs])) if obs.any() else 1.0, 1e-12)
    others = [scaled[m] for m in rec.motor_ids if m != motor_id]
    peers = np.median(np.stack(others), axis=0) if others else np.zeros_like(x)
    change = np.diff(speed, prepend=speed[:1]) if causal else np.gradient(speed)
    current = np.column_stack([*_signal_columns(x, causal=causal), speed, change, peers])
    deviation = speed_deviation(rec, motor_id, causal=causal)
    speed_columns = np.column_stack(_signal_columns(deviation, causal=causal))
    truth = np.asarray(rec.ground_truth_contact[motor_id]).astype(bool)
    bins, frac = truth_phase_map(
        trace.position_rad, truth, obs, spoke_count=spoke_count, bins=MAP_BINS
    )
    phase = np.column_stack([frac[(bins + v) % MAP_BINS] for v in (0, *MAP_NEIGHBOURS)])
    return current, speed_columns, phase


@dataclasses.dataclass(slots=True)
class Prepared:
    """One recording with its features per wheel (:func:`wheel_features`)."""

    name: str
    rec: Recording
    current: dict[str, np.ndarray]
    speed: dict[str, np.ndarray]
    phase: dict[str, np.ndarray]


def prepare(name: str, rec: Recording, spoke_count: int, *, causal: bool = False) -> Prepared:
    """The features of every wheel of ``rec`` (run ``name``; ``causal``: :func:`wheel_features`)."""
    scaled = {m: scaled_current(rec, m) for m in rec.motor_ids}
    feats = {m: wheel_features(rec, m, spoke_count, scaled, causal=causal) for m in rec.motor_ids}
    return Prepared(name, rec, *({m: f[i] for m, f in feats.items()} for i in range(3)))


def _simulate(
    runs: int | None, causal: bool, progress: Callable[[str], None]
) -> list[tuple[str, Prepared]]:
    from rimless.sim import suite

    specs = [s for s in suite(SUITE) if s.case in DRIVING_CASES][:runs]
    return [
        (f"{gain:g}", prepare(spec.name, rec, params.geometry.spoke_count, causal=causal))
        for _, spec, params, gain, rec in simulate_runs(
            specs, CURRENT_GAINS, progress=progress, label="ceiling"
        )
    ]


def _columns(run: Prepared, motor_id: str, variant: str) -> np.ndarray:
    """The classifier's columns for ``variant``: its parts ("current", "speed", "map") joined
    by "+"."""
    parts = {"current": run.current, "speed": run.speed, "map": run.phase}
    return np.column_stack([parts[p][motor_id] for p in variant.split("+")])


def fit_predict(
    train: Sequence[Prepared], test: Sequence[Prepared], variant: str, *, trees: int = TREES
) -> list[dict[str, np.ndarray]]:
    """Fit the classifier of ``variant`` ("current" or "map+current") on ``train``'s ground
    truth where the drive is on; its 0/1 contact for every wheel and sample of each ``test``."""
    import lightgbm as lgb

    xs, ys = [], []
    for run in train:
        for m in run.rec.motor_ids:
            obs = run.rec.observable(m)
            xs.append(_columns(run, m, variant)[obs])
            ys.append(np.asarray(run.rec.ground_truth_contact[m])[obs].astype(float))
    model = lgb.train(
        {
            "objective": "binary",
            "num_leaves": 31,
            "learning_rate": 0.1,
            "verbose": -1,
            "num_threads": 2,
            "deterministic": True,
            "seed": 0,
        },
        lgb.Dataset(np.concatenate(xs), np.concatenate(ys)),
        trees,
    )
    return [
        {
            m: (np.asarray(model.predict(_columns(run, m, variant))) > 0.5).astype(np.uint8)
            for m in run.rec.motor_ids
        }
        for run in test
    ]


def measure(
    *,
    runs: int | None = None,
    causal: bool = False,
    speed: bool = False,
    progress: Callable[[str], None] = lambda s: None,
) -> dict[str, dict[str, dict[str, Any]]]:
    """Pooled metrics per variant and gain (module docstring; ``causal``:
    :func:`wheel_features`; ``speed``: :data:`SPEED_VARIANTS` as well)."""
    sims = _simulate(runs, causal, progress)
    names = sorted({run.name for _, run in sims})
    variants = VARIANTS + (SPEED_VARIANTS if speed else ())
    pools = {v: {f"{g:g}": Pooled() for g in CURRENT_GAINS} for v in variants}
    for run_name in names:
        test = [(g, r) for g, r in sims if r.name == run_name]
        train = [r for _, r in sims if r.name != run_name]
        for g, r in test:
            contact = {m: (r.phase[m][:, 0] > 0.5).astype(np.uint8) for m in r.rec.motor_ids}
            pools["map"][g].add(r.name, r.rec, contact, contact)
        for variant in (v for v in variants if v != "map"):  # "map" needs no fit
            progress(f"fitting {variant} without {run_name}")
            predicted = fit_predict(train, [r for _, r in test], variant)
            for (g, r), contact in zip(test, predicted, strict=True):
                pools[variant][g].add(r.name, r.rec, contact, contact)
    return {v: {g: p.metrics() for g, p in by_gain.items()} for v, by_gain in pools.items()}


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=None, help="first N driving runs only")
    ap.add_argument(
        "--causal", action="store_true", help="the classifier sees no later current sample"
    )
    ap.add_argument(
        "--speed", action="store_true", help="also classifiers given the wheel's speed deviation"
    )
    ap.add_argument("--json", default=None, help="also write the figures to this file")
    ap.add_argument("--force", action="store_true", help="overwrite an existing --json file")
    args = ap.parse_args(argv)
    if args.runs is not None and args.runs < 2:
        ap.error("--runs must be at least 2 (each run is scored by a model fitted on the others)")
    try:
        import lightgbm  # noqa: F401
    except ImportError:
        print("ceiling.py needs LightGBM: pip install -e '.[ceiling]'", file=sys.stderr)
        return 2
    if args.json:
        try:
            check_writable(args.json, force=args.force)
        except RimlessError as exc:
            print(f"ceiling.py: {exc}", file=sys.stderr)
            return 2
    result = measure(
        runs=args.runs,
        causal=args.causal,
        speed=args.speed,
        progress=lambda s: print(s, file=sys.stderr, flush=True),
    )
    keys: tuple[str, ...] = ("accuracy", "f1", "touchdown_recall", "false_touchdown_rate")
    keys += ("latency_ms_median", "latency_ms_p95")
    print("| ceiling | gain | " + " | ".join(keys) + " |")
    print("|---" * (len(keys) + 2) + "|")
    for variant, by_gain in result.items():
        for g, m in by_gain.items():
            cells = ["-" if m[k] is None else f"{m[k]:.3g}" for k in keys]
            print(f"| {variant} | {g} | " + " | ".join(cells) + " |")
    if args.json:
        with atomic_write(args.json, force=args.force) as tmp:
            tmp.write_text(json.dumps(json_ready(result), indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
