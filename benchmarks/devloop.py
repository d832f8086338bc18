"""The development loop of ``docs/detection-log.md``: cached simulator runs, scored fast.

``rimless bench`` simulates every run afresh and scores every detector (about ten minutes on 2
cores). Trying a change to a detector needs one detector on the same recordings, again and
again, and the runs that changed. This script keeps the recordings as canonical HDF5 in a cache
directory and scores one detector on them, pooled the way the benchmark pools
(:class:`rimless.bench.quality.Pooled`):

``benchmark``
    ``rimless.sim.suite("benchmark")`` at current gains 1 and 0.1
    (:data:`rimless.bench.quality.CURRENT_GAINS`); scored over the driving cases
    (:data:`rimless.bench.quality.DRIVING_CASES`), per gain: issue 4's figures.
``generalization``
    ``rimless.sim.suite("generalization")``, each run at its own gain.
``probe``
    :data:`PROBE_RUNS` fresh runs drawn by :func:`probe_specs` (``--probe-seed``): cases tripod,
    synchronous, rough and rough tripod in turn, speed 0.5-5 rad/s, 12 s, current gain
    log-uniform 0.05-3, load x0.7-1.5, 3-5 spokes, velocity-loop bandwidth log-uniform 4-40 Hz,
    spoke deflection 1-8 mm and foot time constant 8-30 ms. Held out from every constant's
    choice; the seed 20261225 draws "the re-drawn probe" of the log's entry of 2026-12-24,
    18-21 UTC.
``slopes``
    :func:`slope_specs`: the tripod and synchronous gaits on level ground and on slopes of
    +-0.09, +-0.17 and +-0.35 rad (5, 10 and 20 degrees, positive uphill) at 1 and 3 rad/s, and
    random driving on rough ground at +-0.17 rad, 15 s each, every run at current gains 1 and
    0.1 and scored per gain (physics no other suite has: a slope adds the weight's component
    along it to every stance).
``spokes``
    :func:`spoke_specs`: the tripod and synchronous gaits on flat ground with 3, 4, 5 and 6
    spokes at 1, 2 and 4 rad/s, two runs (seeds) of each, 15 s, every run at current gains
    0.1, 0.3 and 1, scored per gain, spoke count and gait: how the detector fares as the
    spokes multiply and the air phases shorten.
``operator``
    :func:`operator_specs`: the lifted rover and the free-spinning wheel (in the air
    throughout), the tripod and synchronous gaits on flat ground and the wheel on flat ground,
    each driven by the operator's random commands (speed changes, stops, reversing, turns;
    ``commands="operator"`` of :func:`rimless.sim.simulate`) at scales 1 and 2.5 rad/s, two
    runs (seeds) of each, 30 s, every run at current gains 1 and 0.1, scored per gain and case:
    Protocol A's case 1 driven from a gamepad, and the gaits with stops and reversals.

Each run is detected as ``rimless detect`` does without a calibration (self-calibrating), with
the run's own rover parameters (:meth:`rimless.sim.SimSpec.params`). ``--set MODULE.NAME=VALUE``
replaces a module constant in every worker before detecting (a literal, read by
:func:`ast.literal_eval`), so a constant's sweep needs no edit of the source. Usage::

    python benchmarks/devloop.py simulate benchmark generalization probe slopes spokes \\
        --cache /tmp/rimless-dev
    python benchmarks/devloop.py score benchmark --cache /tmp/rimless-dev --per-run base.json
    python benchmarks/devloop.py score benchmark --cache /tmp/rimless-dev \\
        --set rimless.detect.template.RAMP_HALF_FRACTION=0.5 --against base.json
    python benchmarks/devloop.py layers benchmark --cache /tmp/rimless-dev
    python benchmarks/devloop.py truthmap benchmark --cache /tmp/rimless-dev
    python benchmarks/devloop.py errors benchmark --cache /tmp/rimless-dev
    python benchmarks/devloop.py calibration benchmark --cache /tmp/rimless-dev

``score --method always-contact`` scores the trivial detector that publishes contact on
every sample, the baseline a detector has to beat where a gait is nearly always on the ground.
``score`` prints one line per gain (accuracy, F1, touchdown recall, false touchdowns per true
one, latency median / p95 in ms); ``--per-run FILE`` writes every run's own figures as JSON and
``--against FILE`` prints the runs whose figures differ from such a file. ``layers`` splits
our detector's online errors by the layer that published each decision (machine, map,
warm-up) and counts those in reversed motion (:func:`layer_errors`). ``truthmap`` sets the
samples our gait-phase map publishes against the truth's own map of each run
(:func:`truth_map_errors`: how much better a map could decide from the angle alone).
``errors`` counts our detector's wrong decisions by kind and run length
(:func:`error_kinds`, :func:`rimless.evaluate.error_kind_counts`: late and early touchdowns and
liftoffs, air gaps in a stance and bridged ones, missed and false stances). ``calibration``
runs ``rimless calibrate`` on each run alone against the simulator's true gains, offsets and
angle references (:func:`calibration_errors`).
``--perturb NAME`` detects and scores every run perturbed by one of the benchmark's
robustness perturbations (:data:`rimless.bench.robustness.PERTURBATIONS`, e.g.
``offset-0.3A``), drawn from the run's own seed; ``--perturb inertia-oracle`` scores the runs
with the drive chain's inertia current removed at the true current gain (:func:`inertia_oracle`,
a what-if of the log's entry of 2026-12-25, 05:00 UTC). ``simulate --rate HZ`` simulates the motion
controllers sampling at another rate than the simulator's 100 Hz
(:meth:`rimless.sim.config.Integration.at_rate`), into a cache of its own: a cache holds one
rate (``devloop.json`` in it). Simulating the first four suites takes about
30 s on 2 cores (``--jobs``), ``spokes`` 12 s more; scoring one about 20-35 s (``spokes`` 45 s).
"""

from __future__ import annotations

import argparse
import ast
import dataclasses
import importlib
import itertools
import json
import math
import sys
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple, TypeAlias, TypeVar

import numpy as np

from rimless.bench.quality import CURRENT_GAINS, DRIVING_CASES, Pooled
from rimless.bench.robustness import PERTURBATIONS
from rimless.detect import DetectionResult, calibrate, detect
from rimless.detect.result import LAYER_HELD, LAYER_MAP
from rimless.detect.result import LAYER_NAMES as OURS_LAYER_NAMES
from rimless.errors import RimlessError
from rimless.evaluate import (
    ERROR_KINDS,
    ERROR_LENGTHS_SAMPLES,
    error_kind_counts,
    truth_phase_labels,
)
from rimless.io import read_recording, write_recording
from rimless.io.atomic import atomic_write, check_writable
from rimless.model.drive import inertia_at_motor_kg_m2
from rimless.params import load_params
from rimless.recording import MotorTrace, Recording
from rimless.sim import SimSpec, suite
from rimless.sim.config import Compliance, DriveTuning, Integration

SUITES = ("benchmark", "generalization", "probe", "slopes", "spokes", "operator")
PERTURBATION_NAMES = tuple(p.name for p in PERTURBATIONS)
PROBE_RUNS = 60
PROBE_SEED = 20261225
PROBE_DURATION_S = 12.0
"""Length of each probe run, s."""
_PROBE_CASES: tuple[tuple[str, str | None], ...] = (
    ("rover-tripod", None),
    ("rover-sync", None),
    ("rover-rough", None),
    ("rover-rough", "tripod"),
)


def probe_specs(seed: int = PROBE_SEED, runs: int = PROBE_RUNS) -> list[SimSpec]:
    """The probe's runs (module docstring), the same for the same seed."""
    rng = np.random.default_rng(seed)
    specs = []
    for k in range(runs):
        case, gait = _PROBE_CASES[k % len(_PROBE_CASES)]
        speed = float(rng.uniform(0.5, 5.0))
        gain = float(np.exp(rng.uniform(math.log(0.05), math.log(3.0))))
        load = float(rng.uniform(0.7, 1.5))
        spokes = int(rng.integers(3, 6))
        bandwidth = float(np.exp(rng.uniform(math.log(4.0), math.log(40.0))))
        deflection = float(rng.uniform(0.001, 0.008))
        foot = float(rng.uniform(0.008, 0.03))
        specs.append(
            SimSpec(
                name=f"p{k:02d}_{case}{'-' + gait if gait else ''}",
                case=case,
                gait=gait,
                speed_rad_s=speed,
                duration_s=PROBE_DURATION_S,
                seed=9000 + k,
                current_gain=gain,
                load_scale=load,
                spoke_count=spokes,
                tuning=DriveTuning(velocity_bandwidth_hz=bandwidth),
                compliance=Compliance(spoke_static_deflection_m=deflection, foot_timeconst_s=foot),
            )
        )
    return specs


SLOPES_RAD = (-0.35, -0.17, -0.09, 0.0, 0.09, 0.17, 0.35)
"""The ``slopes`` suite's ground inclinations, rad (positive uphill)."""
SLOPE_DURATION_S = 15.0
"""Length of each ``slopes`` run, s."""


def slope_specs() -> list[SimSpec]:
    """The ``slopes`` suite's runs (module docstring), each at current gain 1 (the suite
    scores each at both gains, :func:`suite_runs`)."""
    shapes = [
        (case, slope, speed)
        for case in ("rover-tripod", "rover-sync")
        for speed in (1.0, 3.0)
        for slope in SLOPES_RAD
    ] + [("rover-rough", slope, 2.0) for slope in (-0.17, 0.17)]
    return [
        SimSpec(
            name=f"s{k:02d}_{case}_{slope:+.2f}rad_{speed:g}rad-s",
            case=case,
            speed_rad_s=speed,
            duration_s=SLOPE_DURATION_S,
            slope_rad=slope,
            seed=9500 + k,
        )
        for k, (case, slope, speed) in enumerate(shapes)
    ]


SPOKE_COUNTS = (3, 4, 5, 6)
"""The ``spokes`` suite's spoke counts."""
SPOKES_SPEEDS_RAD_S = (1.0, 2.0, 4.0)
"""The ``spokes`` suite's commanded wheel speeds, rad/s."""
SPOKES_GAINS = (0.1, 0.3, 1.0)
"""The ``spokes`` suite's current gains (each run at all three, scored per gain)."""
SPOKES_SEEDS = 2
"""Runs of each shape of the ``spokes`` suite, each its own seed."""
SPOKES_DURATION_S = 15.0
"""Length of each ``spokes`` run, s."""


def spoke_specs() -> list[SimSpec]:
    """The ``spokes`` suite's runs (module docstring), each at current gain 1 (the suite
    scores each at every gain of :data:`SPOKES_GAINS`, :func:`suite_runs`)."""
    shapes = [
        (spokes, case, speed)
        for spokes in SPOKE_COUNTS
        for case in ("rover-tripod", "rover-sync")
        for speed in SPOKES_SPEEDS_RAD_S
        for _ in range(SPOKES_SEEDS)
    ]
    return [
        SimSpec(
            name=f"n{k:03d}_{case}_{spokes}-spokes_{speed:g}rad-s",
            case=case,
            speed_rad_s=speed,
            duration_s=SPOKES_DURATION_S,
            seed=9700 + k,
            spoke_count=spokes,
        )
        for k, (spokes, case, speed) in enumerate(shapes)
    ]


OPERATOR_CASES = ("rover-lifted", "wheel-free-spin", "rover-tripod", "rover-sync", "wheel-flat")
"""The ``operator`` suite's cases, each driven by the operator's random commands."""
OPERATOR_SPEEDS_RAD_S = (1.0, 2.5)
"""The ``operator`` suite's command scales, rad/s."""
OPERATOR_SEEDS = 2
"""Runs of each case and speed of the ``operator`` suite, each its own seed."""
OPERATOR_DURATION_S = 30.0
"""Length of each ``operator`` run, s."""


def operator_specs() -> list[SimSpec]:
    """The ``operator`` suite's runs (module docstring), each at current gain 1 (the suite
    scores each at both gains, :func:`suite_runs`)."""
    shapes = [
        (case, speed)
        for case in OPERATOR_CASES
        for speed in OPERATOR_SPEEDS_RAD_S
        for _ in range(OPERATOR_SEEDS)
    ]
    return [
        SimSpec(
            name=f"o{k:02d}_{case}_{speed:g}rad-s",
            case=case,
            commands="operator",
            speed_rad_s=speed,
            duration_s=OPERATOR_DURATION_S,
            seed=9900 + k,
        )
        for k, (case, speed) in enumerate(shapes)
    ]


def _at_gains(specs: Sequence[SimSpec], gains: Sequence[float]) -> list[SimSpec]:
    # every run at every gain (the same physics, one seed per run)
    return [dataclasses.replace(s, current_gain=g) for s in specs for g in gains]


def suite_runs(name: str, *, probe_seed: int = PROBE_SEED) -> list[SimSpec]:
    """Every run of suite ``name``, each at the current gain it is scored at."""
    if name == "benchmark":
        return _at_gains(suite("benchmark"), CURRENT_GAINS)
    if name == "generalization":
        return suite("generalization")
    if name == "probe":
        return probe_specs(probe_seed)
    if name == "slopes":
        return _at_gains(slope_specs(), CURRENT_GAINS)
    if name == "spokes":
        return _at_gains(spoke_specs(), SPOKES_GAINS)
    if name == "operator":
        return _at_gains(operator_specs(), CURRENT_GAINS)
    raise RimlessError(f"suite: must be one of {', '.join(SUITES)}, got {name!r}")


def run_key(spec: SimSpec) -> str:
    """``"<run>@<gain>"``: the run's name in the cache and in ``--per-run`` files."""
    return f"{spec.name}@{spec.current_gain:g}"


def _path(cache: Path, suite_name: str, spec: SimSpec) -> Path:
    return cache / suite_name / f"{run_key(spec)}.h5"


_T = TypeVar("_T")
_R = TypeVar("_R")


def _map(fn: Callable[[_T], _R], items: Sequence[_T], *, jobs: int) -> list[_R]:
    # in worker processes, or in this one (jobs <= 1: tests, a debugger)
    if jobs <= 1:
        return [fn(item) for item in items]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(fn, items))


DEFAULT_RATE_HZ = 1.0 / Integration().control_period_s
"""The simulator's controller rate, Hz (:class:`rimless.sim.config.Integration`: 100)."""
_CACHE_INFO = "devloop.json"  # (in the cache: the controller rate its runs were simulated at)


def _simulate(job: tuple[SimSpec, str, float]) -> str:
    spec, path, rate_hz = job
    if not Path(path).exists():
        integration = Integration.at_rate(rate_hz)  # (at 100 Hz the simulator's default)
        write_recording(path, spec.run(params=load_params(), integration=integration))
    return path


def _claim_rate(cache: Path, rate_hz: float) -> None:
    # one controller rate per cache: its runs are named by suite, run and gain only
    info = cache / _CACHE_INFO
    if info.exists():
        held = float(json.loads(info.read_text())["rate_hz"])
        if held != rate_hz:
            raise RimlessError(
                f"{cache}: holds runs simulated at {held:g} Hz, not {rate_hz:g} Hz; "
                "give another --cache"
            )
        return
    cache.mkdir(parents=True, exist_ok=True)
    with atomic_write(info, force=False) as tmp:
        tmp.write_text(json.dumps({"rate_hz": rate_hz}) + "\n")


def simulate_suites(
    names: Sequence[str],
    *,
    cache: Path,
    jobs: int,
    probe_seed: int,
    rate_hz: float = DEFAULT_RATE_HZ,
) -> int:
    """Simulate every run of the suites not yet in the cache, with the motion controllers
    sampling at ``rate_hz``; the number of runs. A cache holds runs of one rate only
    (``devloop.json`` in it says which)."""
    Integration.at_rate(rate_hz)  # (a bad rate fails here, not in every worker)
    _claim_rate(cache, rate_hz)
    todo = []
    for name in names:
        (cache / name).mkdir(parents=True, exist_ok=True)
        todo += [
            (s, str(_path(cache, name, s)), rate_hz)
            for s in suite_runs(name, probe_seed=probe_seed)
        ]
    return len(_map(_simulate, todo, jobs=jobs))


def parse_setting(text: str) -> tuple[str, str, Any]:
    """``"MODULE.NAME=VALUE"`` as (module, name, value); the value a Python literal."""
    target, sep, value = text.partition("=")
    module, dot, name = target.rpartition(".")
    if not sep or not dot or not module or not name:
        raise RimlessError(f"--set: expected MODULE.NAME=VALUE, got {text!r}")
    try:
        literal = ast.literal_eval(value)
    except (ValueError, SyntaxError) as exc:
        raise RimlessError(f"--set {target}: {value!r} is not a Python literal") from exc
    return module, name, literal


def apply_settings(settings: Sequence[tuple[str, str, Any]]) -> None:
    """Replace each module constant (it must exist)."""
    for module, name, value in settings:
        mod = importlib.import_module(module)
        if not hasattr(mod, name):
            raise RimlessError(f"--set: {module} has no {name}")
        setattr(mod, name, value)


def inertia_oracle(rec: Recording, spec: SimSpec) -> Recording:
    """The recording with each wheel's current less its drive chain's inertia current, an
    oracle for the development log (``--perturb inertia-oracle``), not a detector's input.

    The inertia current is ``g k (w[k] - w[k-1]) / dt``: ``k`` the model's inertia at the motor
    (:func:`rimless.model.drive.inertia_at_motor_kg_m2`, kg m^2) times the gear ratio over the
    torque constant, A s^2/rad at the wheel, of the run's own parameters; ``dt`` the nominal
    sample period, s; ``g`` the wheel's true current gain (the simulator's
    ``ground_truth_current_gain_<id>`` attr, which no rover reports: a detector would have to
    estimate it). The speed's backward difference, so that sample ``k`` needs nothing after
    it. What remains is the motor torque less ``J dw/dt``, the external torque of the momentum
    observer (Haddadin et al. 2017) plus friction.
    """
    params = spec.params(load_params())
    drive = params.drive
    k = inertia_at_motor_kg_m2(params) * drive.gear_ratio / drive.torque_constant_nm_per_a
    dt = 1.0 / rec.sample_rate_hz
    motors = {}
    for m, trace in rec.motors.items():
        gain = rec.attrs.get(f"ground_truth_current_gain_{m}")
        if not isinstance(gain, float):
            raise RimlessError(f"{rec.source}: no ground_truth_current_gain_{m} (not simulated?)")
        w = np.asarray(trace.velocity_rad_s, dtype=np.float64)
        acceleration = np.diff(w, prepend=w[:1]) / dt
        current = np.asarray(trace.current_a, dtype=np.float64) - gain * k * acceleration
        motors[m] = dataclasses.replace(trace, current_a=current)
    return dataclasses.replace(rec, motors=motors)


DEV_PERTURBATIONS: dict[str, Callable[[Recording, SimSpec], Recording]] = {
    "inertia-oracle": inertia_oracle
}
"""``--perturb`` names of this script's own what-ifs, beside the benchmark's perturbations."""


def _perturbation(name: str) -> Callable[[Recording, SimSpec], Recording]:
    if name in DEV_PERTURBATIONS:
        return DEV_PERTURBATIONS[name]
    pert = next((p for p in PERTURBATIONS if p.name == name), None)
    if pert is None:
        names = ", ".join((*PERTURBATION_NAMES, *DEV_PERTURBATIONS))
        raise RimlessError(f"--perturb: must be one of {names}, got {name!r}")
    return lambda rec, spec: pert.apply(rec, spec.current_gain, spec.seed)


def _recording(path: Path | str, spec: SimSpec, perturbation: str | None) -> Recording:
    # a cached run as detected and scored: as simulated, or perturbed from the run's own seed
    rec = read_recording(path)
    if perturbation is None:
        return rec
    return _perturbation(perturbation)(rec, spec)


def _cached_runs(
    name: str, *, cache: Path, probe_seed: int, perturbation: str | None
) -> list[SimSpec]:
    # suite `name`'s scored runs (_gain_key: not the benchmark's runs that do not drive), every
    # one of them in the cache (else: how to simulate them)
    if perturbation is not None:
        _perturbation(perturbation)  # (an unknown name fails here, not in every worker)
    specs = [s for s in suite_runs(name, probe_seed=probe_seed) if _gain_key(name, s) is not None]
    missing = [run_key(s) for s in specs if not _path(cache, name, s).exists()]
    if missing:
        raise RimlessError(
            f"{cache / name}: {len(missing)} runs not simulated (first {missing[0]}); "
            f"run: devloop.py simulate {name} --cache {cache}"
        )
    return specs


def _gain_key(name: str, spec: SimSpec) -> str | None:
    # the pool a run is scored in (None: not scored, a benchmark run that does not drive)
    if name == "slopes":
        return f"{spec.current_gain:g}"
    if name == "spokes":
        gait = spec.case.removeprefix("rover-")
        return f"{spec.current_gain:g}, {spec.spoke_count} spokes, {gait}"
    if name == "operator":
        return f"{spec.current_gain:g}, {spec.case}"
    if name != "benchmark":
        return "own"
    return f"{spec.current_gain:g}" if spec.case in DRIVING_CASES else None


ALWAYS_CONTACT = "always-contact"
"""``--method`` of the trivial baseline: contact on every sample (module docstring)."""


def _detect(
    job: tuple[SimSpec, str, str, bool, tuple[tuple[str, str, Any], ...], str | None],
) -> tuple[str, dict[str, np.ndarray], dict[str, np.ndarray]]:
    spec, path, method, online, settings, perturbation = job
    apply_settings(settings)
    rec = _recording(path, spec, perturbation)
    if method == ALWAYS_CONTACT:
        ones = {m: np.ones(len(rec.time_s)) for m in rec.motor_ids}
        return run_key(spec), ones, ones
    res = detect(rec, method=method, online=online, params=spec.params(load_params()))
    contact = {m: np.asarray(v) for m, v in res.contact.items()}
    probability = {m: np.asarray(v) for m, v in res.probability.items()}
    return run_key(spec), contact, probability


@dataclasses.dataclass(frozen=True, slots=True)
class Scores:
    """Pooled metrics per gain key (``"1"``, ``"0.1"``, or ``"own"``) and each run's own."""

    pooled: dict[str, dict[str, Any]]
    per_run: dict[str, dict[str, Any]]


def score_suite(
    name: str,
    *,
    cache: Path,
    method: str = "ours",
    online: bool = True,
    settings: Sequence[tuple[str, str, Any]] = (),
    jobs: int = 2,
    probe_seed: int = PROBE_SEED,
    perturbation: str | None = None,
) -> Scores:
    """Detect and score every cached run of suite ``name`` (module docstring), each perturbed
    by the robustness perturbation named ``perturbation`` if one is given."""
    specs = _cached_runs(name, cache=cache, probe_seed=probe_seed, perturbation=perturbation)
    work = [
        (s, str(_path(cache, name, s)), method, online, tuple(settings), perturbation)
        for s in specs
    ]
    decided = _map(_detect, work, jobs=jobs)
    pooled: dict[str, Pooled] = {}
    per_run: dict[str, dict[str, Any]] = {}
    for spec, (key, contact, probability) in zip(specs, decided, strict=True):
        gain_key = _gain_key(name, spec)
        assert gain_key is not None  # (_cached_runs: scored runs only)
        rec = _recording(_path(cache, name, spec), spec, perturbation)
        pooled.setdefault(gain_key, Pooled()).add(spec.name, rec, contact, probability)
        one = Pooled()
        one.add(spec.name, rec, contact, probability)
        per_run[key] = one.metrics()
    return Scores({k: p.metrics() for k, p in pooled.items()}, per_run)


LAYER_NAMES = OURS_LAYER_NAMES[: LAYER_HELD + 1]
"""What published a decision of ours online (:data:`rimless.detect.result.LAYER_NAMES`), the rows
of :func:`layer_errors`; its last row is the reversed motion."""
REVERSED_MIN_SPEED_RAD_S = 0.05
"""Reversed motion: turning against the direction of most of the wheel's scored samples
faster than this, rad/s (ours' direction deadband)."""
COUNT_COLUMNS = ("samples", "wrong", "contact in the air", "air in contact")
"""The columns of :func:`layer_errors`."""


_CountJob: TypeAlias = tuple[SimSpec, str, tuple[tuple[str, str, Any], ...], str | None]
"""A run to count our detector's decisions of: its spec, cached path, settings, perturbation."""


def _ours_online(job: _CountJob) -> tuple[SimSpec, Recording, DetectionResult]:
    # one cached run (perturbed as asked) and our detector's online result on it, the settings
    # applied in this worker
    spec, path, settings, perturbation = job
    apply_settings(settings)
    rec = _recording(path, spec, perturbation)
    return spec, rec, detect(rec, method="ours", online=True, params=spec.params(load_params()))


class _Wheel(NamedTuple):
    # one wheel of a run our detector decided online: the trace, the truth, the scored samples,
    # the published decisions and the layer that published each
    trace: MotorTrace
    truth: np.ndarray
    scored: np.ndarray
    got: np.ndarray
    layer: np.ndarray


def _ours_wheels(job: _CountJob) -> tuple[SimSpec, list[_Wheel]]:
    # _ours_online's run, and each of its wheels that has a ground truth
    spec, rec, res = _ours_online(job)
    wheels = []
    for m in rec.motor_ids:
        if m not in rec.ground_truth_contact:
            continue
        layer = res.traces[m].layer
        assert layer is not None  # (ours)
        wheels.append(
            _Wheel(
                rec.motors[m],
                np.asarray(rec.ground_truth_contact[m], dtype=bool),
                rec.observable(m),
                np.asarray(res.contact[m], dtype=bool),
                layer,
            )
        )
    return spec, wheels


def _layer_counts(job: _CountJob) -> Any:
    _, wheels = _ours_wheels(job)
    counts = np.zeros((len(LAYER_NAMES) + 1, len(COUNT_COLUMNS)), dtype=np.int64)
    for trace, truth, scored, got, layer in wheels:
        vel = trace.velocity_rad_s
        usual = np.sign(np.median(vel[scored])) if scored.any() else 0.0
        reversed_ = scored & (np.sign(vel) == -usual) & (np.abs(vel) > REVERSED_MIN_SPEED_RAD_S)
        rows = [scored & (layer == k) for k in range(len(LAYER_NAMES))]
        for row, sel in enumerate([*rows, reversed_]):
            counts[row] += [
                sel.sum(),
                (sel & (got != truth)).sum(),
                (sel & got & ~truth).sum(),
                (sel & ~got & truth).sum(),
            ]
    return counts


def layer_errors(name: str, *, cache: Path, **options: Any) -> dict[str, Any]:
    """Our detector online on every cached run of suite ``name``, its scored samples counted
    per gain key (as :func:`score_suite` pools them) and publishing layer: an integer array,
    a row per :data:`LAYER_NAMES` and a last one for the reversed motion
    (:data:`REVERSED_MIN_SPEED_RAD_S`), a column per :data:`COUNT_COLUMNS`. Options as
    :func:`score_suite`'s (``cache``, ``settings``, ``jobs``, ``probe_seed``, ``perturbation``)."""
    return _pooled_counts(_layer_counts, name, cache=cache, **options)


def _pooled_counts(
    counter: Callable[[_CountJob], Any],
    name: str,
    *,
    cache: Path,
    settings: Sequence[tuple[str, str, Any]] = (),
    jobs: int = 2,
    probe_seed: int = PROBE_SEED,
    perturbation: str | None = None,
    combine: Callable[[list[Any]], Any] = sum,
) -> dict[str, Any]:
    # counter's array of every cached run of suite `name`, combined per gain key (summed, or
    # as `combine` makes one of the runs' arrays in their order)
    specs = _cached_runs(name, cache=cache, probe_seed=probe_seed, perturbation=perturbation)
    work = [(s, str(_path(cache, name, s)), tuple(settings), perturbation) for s in specs]
    per_gain: dict[str, list[Any]] = {}
    for spec, counts in zip(specs, _map(counter, work, jobs=jobs), strict=True):
        gain_key = _gain_key(name, spec)
        assert gain_key is not None  # (_cached_runs: scored runs only)
        per_gain.setdefault(gain_key, []).append(counts)
    return {k: combine(v) for k, v in per_gain.items()}


TRUTH_MAP_COLUMNS = (
    "samples",
    "map published",
    "ours right where the map published",
    "truth's map right where the map published",
    "ours right",
    "truth's map right",
)
"""The counts of :func:`truth_map_errors`."""


def _truth_map_counts(job: _CountJob) -> Any:
    spec, wheels = _ours_wheels(job)
    spokes = spec.params(load_params()).geometry.spoke_count
    counts = np.zeros(len(TRUTH_MAP_COLUMNS), dtype=np.int64)
    for trace, truth, scored, got, layer in wheels:
        hindsight = truth_phase_labels(trace.position_rad, truth, scored, spoke_count=spokes)
        mapped = scored & (layer == LAYER_MAP)
        counts += [
            scored.sum(),
            mapped.sum(),
            (mapped & (got == truth)).sum(),
            (mapped & (hindsight == truth)).sum(),
            (scored & (got == truth)).sum(),
            (scored & (hindsight == truth)).sum(),
        ]
    return counts


def truth_map_errors(name: str, *, cache: Path, **options: Any) -> dict[str, Any]:
    """Our gait-phase map against the truth's own (:func:`rimless.evaluate.truth_phase_labels`:
    each wheel's contact fraction per bin of the spoke period over the whole run, the best that
    deciding from the angle alone can do): our detector online on every cached run of suite
    ``name``, counted per gain key as :func:`score_suite` pools them, a column per
    :data:`TRUTH_MAP_COLUMNS`. Where ours' map loses to the truth's on the samples it
    publishes, its labels are what to mend; where both lose, the gait is not periodic. Options as
    :func:`score_suite`'s (``cache``, ``settings``, ``jobs``, ``probe_seed``, ``perturbation``)."""
    return _pooled_counts(_truth_map_counts, name, cache=cache, **options)


def _error_kind_counts(job: _CountJob) -> Any:
    # every wheel's error_kind_counts, and a last row: the scored samples in its first column
    _, wheels = _ours_wheels(job)
    counts = np.zeros((len(ERROR_KINDS) + 1, len(ERROR_LENGTHS_SAMPLES) + 1), dtype=np.int64)
    for _trace, truth, scored, got, _layer in wheels:
        counts[:-1] += error_kind_counts(truth, got, scored)
        counts[-1, 0] += int(scored.sum())
    return counts


def error_kinds(name: str, *, cache: Path, **options: Any) -> dict[str, Any]:
    """Our detector online on every cached run of suite ``name``, its wrong decisions counted
    by kind and run length (:func:`rimless.evaluate.error_kind_counts`) per gain key as
    :func:`score_suite` pools them: an integer array, a row per
    :data:`rimless.evaluate.ERROR_KINDS` and a last one whose first column is the scored
    samples. Options as
    :func:`score_suite`'s (``cache``, ``settings``, ``jobs``, ``probe_seed``, ``perturbation``)."""
    return _pooled_counts(_error_kind_counts, name, cache=cache, **options)


def error_kind_lines(label: str, counts: Any) -> list[str]:
    """:func:`error_kinds`' counts of one gain key as text, per cent of the scored samples."""
    total = max(int(counts[-1, 0]), 1)
    bins = [f"1-{ERROR_LENGTHS_SAMPLES[0]}"]
    bins += [f"{a + 1}-{b}" for a, b in itertools.pairwise(ERROR_LENGTHS_SAMPLES)]
    bins.append(f">{ERROR_LENGTHS_SAMPLES[-1]}")
    head = "".join(f"{b:>8s}" for b in bins)
    lines = [
        f"{label}: {int(counts[-1, 0])} scored samples; wrong, per cent of them, by run length "
        "(samples)",
        f"  {'':22s}{head}{'all':>8s}",
    ]
    for kind, row in zip(ERROR_KINDS, counts[:-1].tolist(), strict=True):
        cells = "".join(f"{100.0 * v / total:8.2f}" for v in (*row, sum(row)))
        lines.append(f"  {kind:22s}{cells}")
    return lines


def truth_map_lines(label: str, counts: Any) -> list[str]:
    """:func:`truth_map_errors`' counts of one gain key as text (one line)."""
    n, mapped, ours_m, truth_m, ours, truth = (int(v) for v in counts)
    return [
        f"{label}: {n} scored samples; the map publishes {100.0 * mapped / max(n, 1):.1f} %: "
        f"ours {ours_m / max(mapped, 1):.4f} there, "
        f"the truth's map {truth_m / max(mapped, 1):.4f}; "
        f"all samples: ours {ours / max(n, 1):.4f}, the truth's map {truth / max(n, 1):.4f}"
    ]


def layer_lines(label: str, counts: Any) -> list[str]:
    """:func:`layer_errors`' counts of one gain key as text, per cent of the scored samples."""
    total = int(counts[: len(LAYER_NAMES), 0].sum())
    lines = [f"{label}: {total} scored samples; share, wrong (contact in the air / air in contact)"]
    names = [*LAYER_NAMES, "reversed motion"]
    for row_name, (n, wrong, early, missed) in zip(names, counts.tolist(), strict=True):
        pct = [100.0 * v / max(total, 1) for v in (n, wrong, early, missed)]
        lines.append(
            f"  {row_name:16s} {pct[0]:5.1f} %  wrong {pct[1]:5.2f} % ({pct[2]:.2f} / {pct[3]:.2f})"
        )
    return lines


def _line(label: str, m: dict[str, Any]) -> str:
    def fmt(key: str, spec: str) -> str:
        # (a figure with nothing to count, e.g. the latency with no touchdown matched: "-")
        value = m[key]
        return "-" if value is None else format(value, spec)

    return (
        f"{label}: accuracy {fmt('accuracy', '.4f')}  F1 {fmt('f1', '.4f')}  "
        f"touchdown recall {fmt('touchdown_recall', '.3f')}  "
        f"false {fmt('false_touchdown_rate', '.3f')}  "
        f"latency {fmt('latency_ms_median', '.0f')} / {fmt('latency_ms_p95', '.0f')} ms"
    )


_COMPARED = ("accuracy", "touchdowns_matched", "touchdowns_false")


def differences(before: dict[str, dict[str, Any]], after: dict[str, dict[str, Any]]) -> list[str]:
    """One line per run whose accuracy or touchdown counts differ between two ``per_run``."""
    lines = []
    for key in sorted(set(before) & set(after)):
        a, b = before[key], after[key]
        if any(a[k] != b[k] for k in _COMPARED):
            lines.append(
                f"{key}: accuracy {a['accuracy']:.4f} -> {b['accuracy']:.4f}, touchdowns "
                f"{a['touchdowns_matched']}/{a['touchdowns_true']} -> "
                f"{b['touchdowns_matched']}/{b['touchdowns_true']}, false "
                f"{a['touchdowns_false']} -> {b['touchdowns_false']}"
            )
    return lines


CALIBRATION_COLUMNS = ("gain ratio", "offset error per unit gain, A", "angle reference error, rad")
"""The columns of :func:`calibration_errors`."""


def _calibration_errors(job: _CountJob) -> Any:
    # `rimless calibrate` on one cached run alone, each wheel against the simulator's truth: a
    # row per wheel, a column per CALIBRATION_COLUMNS (NaN: the gain not identified, or no truth)
    spec, path, settings, perturbation = job
    apply_settings(settings)
    rec = _recording(path, spec, perturbation)
    params = spec.params(load_params())
    period = 2.0 * math.pi / params.geometry.spoke_count
    rows = []
    for mid, wheel in sorted(calibrate([rec], params=params).calibration.wheels.items()):
        gain = rec.attrs.get(f"ground_truth_current_gain_{mid}")
        offset = rec.attrs.get(f"ground_truth_current_offset_a_{mid}")
        ref = rec.attrs.get(f"ground_truth_angle_reference_rad_{mid}")
        row = [math.nan] * 3
        if gain is not None and offset is not None:
            g = float(gain)
            if wheel.gain_identified:
                row[0] = wheel.gain / g
            row[1] = (wheel.offset_a - float(offset)) / g
        if ref is not None:
            d = (wheel.angle_reference_rad - float(ref)) % period
            row[2] = min(d, period - d)
        rows.append(row)
    return np.array(rows, dtype=np.float64).reshape(-1, 3)


def calibration_errors(name: str, *, cache: Path, **options: Any) -> dict[str, Any]:
    """:func:`rimless.detect.calibrate` on every cached run of suite ``name`` alone, each wheel
    against the simulator's ``ground_truth_current_gain_<id>``, ``..._offset_a_<id>`` and
    ``ground_truth_angle_reference_rad_<id>``: per gain key (as :func:`score_suite` pools
    them) an array, a row per wheel, a column per :data:`CALIBRATION_COLUMNS` (the fitted
    gain over the true one, the fitted offset less the true one over the true gain, the angle
    reference's distance modulo the spoke period; NaN where not identified). Options as
    :func:`score_suite`'s (``cache``, ``settings``, ``jobs``, ``probe_seed``, ``perturbation``)."""
    return _pooled_counts(_calibration_errors, name, cache=cache, combine=np.concatenate, **options)


def calibration_lines(label: str, rows: Any) -> list[str]:
    """:func:`calibration_errors`' rows of one gain key as text: medians and 90th percentiles."""
    ratio = rows[:, 0][np.isfinite(rows[:, 0])]
    offset = np.abs(rows[:, 1][np.isfinite(rows[:, 1])])
    angle = np.degrees(rows[:, 2][np.isfinite(rows[:, 2])])

    def pair(values: Any, pattern: str) -> str:
        if values.size == 0:
            return "-"
        middle, high = pattern.format(np.median(values)), pattern.format(np.quantile(values, 0.9))
        return f"{middle} (90 %: {high})"

    log_ratio = np.abs(np.log(ratio)) if ratio.size else ratio
    median_ratio = f"{np.median(ratio):.3f}" if ratio.size else "-"
    return [
        f"{label}: {rows.shape[0]} wheels, {ratio.size} gains identified",
        f"  gain: median ratio to the true {median_ratio}, |log ratio| {pair(log_ratio, '{:.3f}')}",
        f"  offset error per unit gain: |.| {pair(offset, '{:.3f}')} A",
        f"  angle reference error: {pair(angle, '{:.1f}')} deg",
    ]


class _Counter(NamedTuple):
    # a counting command: what counts, how its counts print, its help, whose figures they are
    measure: Callable[..., dict[str, Any]]
    lines: Callable[[str, Any], list[str]]
    help: str
    who: str = "ours/online"


_COUNTERS = {
    "layers": _Counter(
        layer_errors,
        layer_lines,
        "our detector's errors per publishing layer and in reversed motion",
    ),
    "truthmap": _Counter(
        truth_map_errors,
        truth_map_lines,
        "our gait-phase map's decisions against the truth's own map",
    ),
    "errors": _Counter(
        error_kinds,
        error_kind_lines,
        "our detector's wrong decisions by kind (late, early, gaps) and run length",
    ),
    "calibration": _Counter(
        calibration_errors,
        calibration_lines,
        "rimless calibrate on each run against the simulator's gains and offsets",
        who="calibrate",
    ),
}
"""The counting commands, by name."""


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    sim = sub.add_parser("simulate", help="simulate the suites' runs into the cache")
    sim.add_argument("suites", nargs="+", choices=SUITES)
    sim.add_argument(
        "--rate",
        type=float,
        default=DEFAULT_RATE_HZ,
        metavar="HZ",
        help="the motion controllers' sample rate, Hz (default 100); one rate per cache",
    )
    score = sub.add_parser("score", help="detect and score one suite's cached runs")
    score.add_argument("suite", choices=SUITES)
    score.add_argument("--method", default="ours")
    score.add_argument("--offline", action="store_true", help="the offline form (default online)")
    score.add_argument("--set", dest="settings", action="append", default=[], metavar="M.NAME=V")
    score.add_argument(
        "--perturb",
        choices=(*PERTURBATION_NAMES, *DEV_PERTURBATIONS),
        help="a robustness perturbation of every run, or inertia-oracle",
    )
    score.add_argument("--per-run", type=Path, help="write every run's figures (JSON)")
    score.add_argument("--against", type=Path, help="print the runs that differ from this file")
    score.add_argument("--force", action="store_true", help="overwrite the --per-run file")
    counters = []
    for command, spec in _COUNTERS.items():
        counter = sub.add_parser(command, help=spec.help)
        counter.add_argument("suite", choices=SUITES)
        counter.add_argument(
            "--set", dest="settings", action="append", default=[], metavar="M.NAME=V"
        )
        counter.add_argument(
            "--perturb",
            choices=(*PERTURBATION_NAMES, *DEV_PERTURBATIONS),
            help="a robustness perturbation, or inertia-oracle",
        )
        counters.append(counter)
    for p in (sim, score, *counters):
        p.add_argument("--cache", type=Path, required=True, help="directory of the recordings")
        p.add_argument("--jobs", type=int, default=2)
        p.add_argument("--probe-seed", type=int, default=PROBE_SEED)
    args = parser.parse_args(argv)
    try:
        if args.command == "simulate":
            n = simulate_suites(
                args.suites,
                cache=args.cache,
                jobs=args.jobs,
                probe_seed=args.probe_seed,
                rate_hz=args.rate,
            )
            print(f"{n} runs in {args.cache}")
            return 0
        settings = [parse_setting(s) for s in args.settings]
        apply_settings(settings)  # (fails here, not in a worker, on a constant that is not there)
        perturbed = f" ({args.perturb})" if args.perturb else ""
        if args.command in _COUNTERS:
            chosen = _COUNTERS[args.command]
            pooled = chosen.measure(
                args.suite,
                cache=args.cache,
                settings=settings,
                jobs=args.jobs,
                probe_seed=args.probe_seed,
                perturbation=args.perturb,
            )
            for gain_key, counts in sorted(pooled.items()):
                label = f"{args.suite}{perturbed} {chosen.who} gain {gain_key}"
                print("\n".join(chosen.lines(label, counts)))
            return 0
        if args.per_run is not None:
            check_writable(args.per_run, force=args.force)  # (before the work, not after)
        scores = score_suite(
            args.suite,
            cache=args.cache,
            method=args.method,
            online=not args.offline,
            settings=settings,
            jobs=args.jobs,
            probe_seed=args.probe_seed,
            perturbation=args.perturb,
        )
        mode = "offline" if args.offline else "online"
        for gain_key, m in sorted(scores.pooled.items()):
            print(_line(f"{args.suite}{perturbed} {args.method}/{mode} gain {gain_key}", m))
        if args.against is not None:
            before = json.loads(args.against.read_text())
            for line in differences(before, scores.per_run):
                print(line)
        if args.per_run is not None:
            with atomic_write(args.per_run, force=args.force) as tmp:
                tmp.write_text(json.dumps(scores.per_run, indent=1))
    except (RimlessError, OSError, ValueError) as exc:
        print(f"devloop: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
