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

:func:`measure_generalization` scores the ``generalization`` suite the same way, each run at its
own current gain (0.3 or 3): physics the benchmark suite does not contain (other speeds,
controller tunings, compliance, four spokes, heavier loads). It has no targets: it says whether
the figures above carry over to recordings nothing was developed on.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterator, Mapping, Sequence
from typing import TYPE_CHECKING, Any, TypeAlias, TypeVar

import numpy as np

from rimless.bench.report import Section
from rimless.bench.targets import QUALITY_GAINS, QUALITY_METRICS, planned_target
from rimless.detect import METHODS, calibrate, detect
from rimless.evaluate import ERROR_KINDS, Evaluation, evaluate, probability_scores
from rimless.params import load_params
from rimless.recording import Recording

if TYPE_CHECKING:
    from rimless.params import Params
    from rimless.sim import SimSpec

__all__ = [
    "CURRENT_GAINS",
    "DRIVING_CASES",
    "GENERALIZATION_SUITE",
    "QUICK_DURATION_S",
    "QUICK_GENERALIZATION_RUNS",
    "QUICK_RUNS",
    "SUITE",
    "measure_generalization",
    "measure_quality",
    "quick_specs",
    "simulate_runs",
]

SUITE = "benchmark"
CURRENT_GAINS = (1.0, 0.1)
GENERALIZATION_SUITE = "generalization"
QUICK_GENERALIZATION_RUNS = 4
"""``--quick`` scores the first runs of the generalization suite only (cut like the others)."""
_OWN = "own"  # the by-gain key of runs scored at the gain their spec names
# run name, recording, contact, contact probability
_Run: TypeAlias = tuple[str, Recording, Mapping[str, np.ndarray], Mapping[str, np.ndarray]]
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


@dataclasses.dataclass(slots=True)
class Pooled:
    """Every (run, wheel) of some runs with ground truth, keyed ``"<run>/<motor id>"`` (the
    benchmark sections' pooling; :mod:`rimless.bench.robustness` fills one per perturbation),
    and the sample rate of the runs (the last one added)."""

    truth: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    contact: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    probability: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    observable: dict[str, np.ndarray] = dataclasses.field(default_factory=dict)
    sample_rate_hz: float = 0.0

    def add(
        self,
        name: str,
        rec: Recording,
        contact: Mapping[str, np.ndarray],
        probability: Mapping[str, np.ndarray],
    ) -> None:
        """Add the wheels of run ``name`` that have ground truth."""
        self.sample_rate_hz = rec.sample_rate_hz
        for motor_id in rec.motor_ids:
            if motor_id not in rec.ground_truth_contact:
                continue
            key = f"{name}/{motor_id}"
            self.truth[key] = np.asarray(rec.ground_truth_contact[motor_id])
            self.contact[key] = np.asarray(contact[motor_id])
            self.probability[key] = np.asarray(probability[motor_id])
            self.observable[key] = rec.observable(motor_id)

    def _evaluation(self) -> Evaluation:
        return evaluate(
            self.truth,
            self.contact,
            sample_rate_hz=self.sample_rate_hz,
            observable=self.observable,
        )

    def metrics(self) -> dict[str, Any]:
        """Pooled metrics (``evaluate``) of the decisions; every value None if nothing was
        added."""
        if not self.truth:
            return dict.fromkeys(_KEYS)
        return _metrics(self._evaluation().pooled)

    def wrong_by_kind(self) -> dict[str, float | None]:
        """The decisions' wrong scored samples per :data:`rimless.evaluate.ERROR_KINDS`, a
        share of the scored samples (:meth:`rimless.evaluate.Evaluation.wrong_by_kind`);
        None if nothing was added."""
        if not self.truth:
            return dict.fromkeys(ERROR_KINDS)
        ev = self._evaluation()
        n = max(ev.pooled.n_samples, 1)
        return {kind: count / n for kind, count in ev.wrong_by_kind().items()}


def _pool(pairs: list[_Run]) -> Pooled:
    pooled = Pooled()
    for run in pairs:
        pooled.add(*run)
    return pooled


def _score(pairs: list[_Run]) -> dict[str, Any]:
    """Pooled metrics over every (run, wheel) of ``pairs``."""
    return _pool(pairs).metrics()


def _probability(pairs: list[_Run]) -> dict[str, Any]:
    """Calibration of the contact probability over every (run, wheel) of ``pairs``."""
    p = _pool(pairs)
    scores = probability_scores(p.truth, p.probability, observable=p.observable, decision=p.contact)
    return scores.to_dict()


def quick_specs(specs: Sequence[SimSpec], runs: int) -> list[SimSpec]:
    """``--quick``: the first ``runs`` specs, each cut to ``QUICK_DURATION_S``."""
    return [
        dataclasses.replace(s, duration_s=min(s.duration_s, QUICK_DURATION_S)) for s in specs[:runs]
    ]


_Gain = TypeVar("_Gain", float, float | None)


def simulate_runs(
    specs: Sequence[SimSpec],
    gains: Sequence[_Gain],
    *,
    progress: Callable[[str], None],
    label: str,
) -> Iterator[tuple[int, SimSpec, Params, _Gain, Recording]]:
    """Simulate every spec at every current gain (None: the spec's own), in that order.

    Yields the spec's index, the spec, its rover parameters (:meth:`SimSpec.params` of the
    embedded set: some runs have five spokes) and the gain with each recording, and reports
    ``"<label>: <i>/<n> <run> at <gain>"`` on ``progress`` before simulating it. The benchmark
    sections (and ``benchmarks/ceiling.py``) all take their runs from here.
    """
    base = load_params()
    for i, spec in enumerate(specs):
        params = spec.params(base)
        for gain in gains:
            at = "its own gain" if gain is None else f"gain {gain:g}"
            progress(f"{label}: {i + 1}/{len(specs)} {spec.name} at {at}")
            run = spec if gain is None else dataclasses.replace(spec, current_gain=gain)
            yield i, spec, params, gain, run.run(params=base)


def _run_suite(
    name: str,
    gains: tuple[float | None, ...],
    *,
    quick_runs: int,
    quick: bool,
    progress: Callable[[str], None],
) -> tuple[list[SimSpec], dict[str, Any], dict[str, dict[str, list[_Run]]]]:
    """Simulate suite ``name`` at each gain (None: the spec's own), run every detector.

    Returns the specs, the quality data common to both sections, and the runs per gain key and
    detector (run name, recording, contact).
    """
    from rimless.sim import suite

    specs = suite(name)
    if quick:
        specs = quick_specs(specs, quick_runs)
    names = detector_names()
    keys = [_OWN if g is None else f"{g:g}" for g in gains]
    results: dict[str, dict[str, list[_Run]]] = {k: {n: [] for n in names} for k in keys}
    for _, spec, params, gain, rec in simulate_runs(specs, gains, progress=progress, label=name):
        key = _OWN if gain is None else f"{gain:g}"
        # (the thesis detectors offline calibrate themselves on the whole recording, as detect()
        # does without a calibration: fitted once, shared by both, the same calibration)
        shared = calibrate([rec], params=params).calibration
        for method in METHODS:
            for online in (False, True):
                given = shared if method != "ours" and not online else None
                res = detect(rec, method=method, online=online, params=params, calibration=given)
                det = f"{method}/{'online' if online else 'offline'}"
                results[key][det].append((spec.name, rec, res.contact, res.probability))
    detectors: dict[str, Any] = {}
    for det in names:
        by_gain = {k: _score(results[k][det]) for k in keys}
        per_case = {run: _score([(run, rec, c, p)]) for run, rec, c, p in results[keys[0]][det]}
        method, mode = det.split("/")
        detectors[det] = {
            "method": method,
            "online": mode == "online",
            **by_gain[keys[0]],
            "by_gain": by_gain,
            "per_case": per_case,
        }
    data: dict[str, Any] = {
        "suite": name,
        "runs": len(specs),
        "cases": [s.name for s in specs],
        "specs": [s.to_dict() for s in specs],
        "current_gains": keys,
        "per_case_gain": keys[0],
        "calibration": "self-calibration per recording (detect() without a calibration)",
        "detectors": detectors,
    }
    return specs, data, results


def measure_quality(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """Simulate the suite at both gains, run every detector, score (module docstring)."""
    specs, data, results = _run_suite(
        SUITE, CURRENT_GAINS, quick_runs=QUICK_RUNS, quick=quick, progress=progress
    )
    driving_runs = {s.name for s in specs if s.case in DRIVING_CASES}
    ours_driving = {
        f"{g:g}": _score([r for r in results[f"{g:g}"]["ours/online"] if r[0] in driving_runs])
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
    data = {
        **data,
        "driving_cases": sorted(driving_runs),
        "ours_online_driving": ours_driving,
        "ours_wrong_by_kind": {
            f"{g:g}": _pool(
                [r for r in results[f"{g:g}"]["ours/online"] if r[0] in driving_runs]
            ).wrong_by_kind()
            for g in CURRENT_GAINS
        },
        "ours_probability": {
            f"{g:g}": _probability(
                [r for r in results[f"{g:g}"]["ours/online"] if r[0] in driving_runs]
            )
            for g in CURRENT_GAINS
        },
    }
    return Section(name="quality", status="measured", data=data, targets=tuple(targets))


def measure_generalization(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """The generalization suite at each run's own gain, every detector (module docstring)."""
    _, data, results = _run_suite(
        GENERALIZATION_SUITE,
        (None,),
        quick_runs=QUICK_GENERALIZATION_RUNS,
        quick=quick,
        progress=progress,
    )
    data["ours_probability"] = {_OWN: _probability(results[_OWN]["ours/online"])}
    data["note"] = (
        "held-out physics (other speeds, controller tunings, compliance, four spokes, loads, "
        "current gains 0.3 and 3); no targets"
    )
    return Section(name="generalization", status="measured", data=data, targets=())
