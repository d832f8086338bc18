"""Detection quality on the simulator's benchmark suite, per case and pooled, every detector.

Every run of ``rimless.sim.suite("benchmark")`` is simulated twice, at current gain 1 (amperes
of winding current) and 0.1 (a sensor reporting a tenth, like the thesis's recordings, ERRATA
scale check), whatever gain the spec itself names. Each detector (``METHODS``, offline and
online) runs with self-calibration, as ``rimless detect`` does without a calibration file, and
the rover parameters of the run (some runs have five spokes). Scores are
:func:`rimless.evaluate.evaluate` against the simulator's ground truth where the drive is on:
per case (gain 1) and pooled over every case and wheel (counts summed, latencies pooled).
Issue 4's targets are checked on our detector, online, pooled over the driving cases only
(:data:`DRIVING_CASES`: the wheel or rover moves over the ground), at each gain.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from rimless.bench.report import Section
from rimless.bench.targets import QUALITY_GAINS, QUALITY_METRICS, planned_target
from rimless.detect import METHODS, detect
from rimless.evaluate import evaluate
from rimless.params import load_params
from rimless.recording import Recording

__all__ = [
    "CURRENT_GAINS",
    "DRIVING_CASES",
    "QUICK_DURATION_S",
    "QUICK_RUNS",
    "SUITE",
    "measure_quality",
]

SUITE = "benchmark"
CURRENT_GAINS = (1.0, 0.1)
QUICK_RUNS = 8
"""``--quick`` scores the first runs of the suite only ..."""
QUICK_DURATION_S = 10.0
"""... each cut to this length, s."""

DRIVING_CASES = ("rover-sync", "rover-tripod", "rover-rough", "wheel-flat", "wheel-rough")
"""Cases whose wheels drive over the ground (the lifted rover, the test bench, the crevice and
the wheel held at a fixed height are not driving)."""

_KEYS = (
    "accuracy",
    "precision",
    "recall",
    "f1",
    "balanced_accuracy",
    "iou",
    "touchdown_recall",
    "false_touchdown_rate",
    "latency_ms_median",
    "latency_ms_p95",
    "touchdowns_true",
    "touchdowns_matched",
    "touchdowns_false",
    "n_samples",
)


def detector_names() -> list[str]:
    """``"<method>/offline"`` and ``"<method>/online"`` for every method."""
    return [f"{m}/{mode}" for m in METHODS for mode in ("offline", "online")]


def _metrics(m: Any) -> dict[str, Any]:
    d = m.to_dict()
    return {k: d.get(k) for k in _KEYS}


def _score(
    pairs: list[tuple[str, Recording, Mapping[str, np.ndarray]]],
) -> dict[str, Any]:
    """Pooled metrics over every (run, wheel) of ``pairs``."""
    truth: dict[str, np.ndarray] = {}
    detected: dict[str, np.ndarray] = {}
    observable: dict[str, np.ndarray] = {}
    rate = pairs[0][1].sample_rate_hz
    for name, rec, contact in pairs:
        for motor_id in rec.motor_ids:
            if motor_id not in rec.ground_truth_contact:
                continue
            key = f"{name}/{motor_id}"
            truth[key] = np.asarray(rec.ground_truth_contact[motor_id])
            detected[key] = np.asarray(contact[motor_id])
            observable[key] = rec.observable(motor_id)
    ev = evaluate(truth, detected, sample_rate_hz=rate, observable=observable)
    return _metrics(ev.pooled)


def measure_quality(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """Simulate the suite at both gains, run every detector, score (module docstring)."""
    from rimless.sim import suite

    specs = suite(SUITE)
    if quick:
        specs = [
            dataclasses.replace(s, duration_s=min(s.duration_s, QUICK_DURATION_S))
            for s in specs[:QUICK_RUNS]
        ]
    base = load_params()
    names = detector_names()
    # results[gain][detector] = list of (run name, recording, contact)
    results: dict[float, dict[str, list[tuple[str, Recording, Mapping[str, np.ndarray]]]]] = {
        g: {n: [] for n in names} for g in CURRENT_GAINS
    }
    for i, spec in enumerate(specs):
        params = spec.params(base)
        for gain in CURRENT_GAINS:
            progress(f"quality: {i + 1}/{len(specs)} {spec.name} at gain {gain:g}")
            rec = dataclasses.replace(spec, current_gain=gain).run(params=base)
            rates = {rec.sample_rate_hz}
            for method in METHODS:
                for online in (False, True):
                    res = detect(rec, method=method, online=online, params=params)
                    name = f"{method}/{'online' if online else 'offline'}"
                    results[gain][name].append((spec.name, rec, res.contact))
            if len(rates) != 1:  # pragma: no cover - the simulator logs at one rate
                raise ValueError("runs at different sample rates")
    detectors: dict[str, Any] = {}
    for name in names:
        by_gain = {f"{g:g}": _score(results[g][name]) for g in CURRENT_GAINS}
        per_case = {run: _score([(run, rec, c)]) for run, rec, c in results[1.0][name]}
        method, mode = name.split("/")
        detectors[name] = {
            "method": method,
            "online": mode == "online",
            **by_gain["1"],
            "by_gain": by_gain,
            "per_case": per_case,
        }
    driving_runs = {s.name for s in specs if s.case in DRIVING_CASES}
    ours_driving = {
        f"{g:g}": _score([r for r in results[g]["ours/online"] if r[0] in driving_runs])
        for g in CURRENT_GAINS
    }
    targets = []
    for gain_key in QUALITY_GAINS:
        for metric in QUALITY_METRICS:
            value = ours_driving[gain_key][metric]
            targets.append(
                planned_target(
                    f"quality.ours_online.gain_{gain_key}.{metric}",
                    None if value is None else float(value),
                )
            )
    data: dict[str, Any] = {
        "suite": SUITE,
        "driving_cases": sorted(driving_runs),
        "ours_online_driving": ours_driving,
        "runs": len(specs),
        "cases": [s.name for s in specs],
        "specs": [s.to_dict() for s in specs],
        "current_gains": [f"{g:g}" for g in CURRENT_GAINS],
        "calibration": "self-calibration per recording (detect() without a calibration)",
        "detectors": detectors,
    }
    return Section(name="quality", status="measured", data=data, targets=tuple(targets))
