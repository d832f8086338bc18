"""Robustness of our detector to what real sensors and loggers do to a recording.

The simulator has one sensor model (noise, ripple, offset, gain spread, jitter, dropped samples:
:mod:`rimless.sim.sensor`). A rover's controller may report something else: a current averaged
by the drive, quantised to its resolution, with another offset on each wheel, noise that is not
white, isolated spikes, a slower log, an angle wrapped to one turn; and its drive may have more
friction than the simulator's, whose current is the motor's datasheet no-load current in the
direction of rotation. :data:`PERTURBATIONS` are
plain functions ``Recording -> Recording`` that do one such thing each;
:func:`measure_robustness` applies every one to the benchmark suite's driving runs
(:data:`rimless.bench.quality.DRIVING_CASES`) at current gain 1 and 0.1 and scores our detector
online, self-calibrated, pooled over runs and wheels, beside the unperturbed figure. There are
no targets: the figures say how much of the quality section's score survives a sensor that is
not the simulator's.

Amplitudes: a noise amplitude and a quantisation step are the sensor's, in reported amperes,
the same at both gains (the simulator's own noise is too); an offset or an offset spread is a
shift of winding current, so it is scaled by the run's current gain; so is a friction current.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping
from typing import Any

import numpy as np
from scipy.signal import lfilter, lfilter_zi

from rimless.bench import quality
from rimless.bench.report import Section
from rimless.detect import detect
from rimless.detect.modelterms import friction_terms
from rimless.recording import MotorTrace, Recording

__all__ = [
    "DECIMATION",
    "FRICTION_A",
    "LOW_PASS_TIME_CONSTANT_S",
    "OFFSET_A",
    "PERTURBATIONS",
    "QUANTISATION_STEP_A",
    "QUICK_RUNS",
    "RED_NOISE_POLE",
    "RED_NOISE_STD_A",
    "SPIKE_AMPLITUDE_A",
    "SPIKE_PROBABILITY",
    "SPREAD_GAIN_FRACTION",
    "SPREAD_OFFSET_A",
    "Perturbation",
    "add_friction",
    "add_red_noise",
    "add_spikes",
    "decimate",
    "low_pass_current",
    "measure_robustness",
    "offset_current",
    "quantise_current",
    "spread_sensors",
    "wrap_angle",
]

QUICK_RUNS = 4
"""``--quick`` scores the first driving runs only, each cut to ``quality.QUICK_DURATION_S``."""


def _with_currents(rec: Recording, currents: Mapping[str, np.ndarray]) -> Recording:
    motors = {
        m: dataclasses.replace(t, current_a=np.asarray(currents[m], dtype=np.float64))
        for m, t in rec.motors.items()
    }
    return dataclasses.replace(rec, motors=motors)


def quantise_current(rec: Recording, *, step_a: float) -> Recording:
    """The current rounded to multiples of ``step_a`` (a controller's resolution), A."""
    if not step_a > 0:
        raise ValueError(f"step_a: must be positive, got {step_a!r}")
    return _with_currents(
        rec, {m: np.round(t.current_a / step_a) * step_a for m, t in rec.motors.items()}
    )


def low_pass_current(rec: Recording, *, time_constant_s: float) -> Recording:
    """The current through a first-order low-pass of ``time_constant_s`` (a drive that reports
    an averaged current), discretised at the sample rate and started in its steady state at the
    first sample (``scipy.signal.lfilter`` with ``lfilter_zi``: no start-up transient)."""
    if not time_constant_s > 0:
        raise ValueError(f"time_constant_s: must be positive, got {time_constant_s!r}")
    pole = math.exp(-1.0 / (rec.sample_rate_hz * time_constant_s))
    b, a = np.array([1.0 - pole]), np.array([1.0, -pole])
    zi = lfilter_zi(b, a)
    out = {}
    for m, t in rec.motors.items():
        x = t.current_a
        y, _ = lfilter(b, a, x, zi=zi * (x[0] if x.size else 0.0))
        out[m] = y
    return _with_currents(rec, out)


def offset_current(rec: Recording, *, offset_a: float) -> Recording:
    """Every wheel's current shifted by ``offset_a``, A (a sensor zero off by that much)."""
    return _with_currents(rec, {m: t.current_a + offset_a for m, t in rec.motors.items()})


def add_friction(rec: Recording, *, friction_a: float) -> Recording:
    """Every wheel's current plus a Coulomb friction current of ``friction_a`` (A) in the
    direction of rotation, ``friction_a tanh(w / w_s)`` with ``w`` the recorded wheel speed (the
    model's friction regressor, :func:`rimless.detect.modelterms.friction_terms`), as the
    simulator adds its own (:mod:`rimless.sim.engine`): a drive whose gearbox and seals need more
    torque than the motor's no-load current. The simulator's friction does not act on the motion
    (its current is computed from the drive torque), so this is the same physics with a stiffer
    drive."""
    out = {}
    for m, t in rec.motors.items():
        smooth_sign, _ = friction_terms(t.velocity_rad_s)
        out[m] = t.current_a + friction_a * smooth_sign
    return _with_currents(rec, out)


def spread_sensors(
    rec: Recording, *, offset_a: float, gain_fraction: float, seed: int
) -> Recording:
    """Each wheel's current given its own offset, uniform in ``+-offset_a`` (A), and gain,
    uniform in ``1 +- gain_fraction`` (six sensors that are not alike), drawn from ``seed``."""
    rng = np.random.default_rng(seed)
    out = {}
    for m, t in rec.motors.items():
        gain = 1.0 + gain_fraction * rng.uniform(-1.0, 1.0)
        out[m] = gain * t.current_a + offset_a * rng.uniform(-1.0, 1.0)
    return _with_currents(rec, out)


def add_red_noise(rec: Recording, *, std_a: float, pole: float, seed: int) -> Recording:
    """Every wheel's current plus AR(1) noise ``e[k] = pole e[k-1] + w[k]``, ``w`` white with
    standard deviation ``std_a`` (A), drawn from ``seed`` (interference that is not white)."""
    if not 0.0 <= pole < 1.0:
        raise ValueError(f"pole: must be in [0, 1), got {pole!r}")
    rng = np.random.default_rng(seed)
    out = {}
    for m, t in rec.motors.items():
        white = rng.normal(0.0, std_a, t.current_a.size)
        out[m] = t.current_a + lfilter([1.0], [1.0, -pole], white)
    return _with_currents(rec, out)


def add_spikes(rec: Recording, *, amplitude_a: float, probability: float, seed: int) -> Recording:
    """Every wheel's current with isolated spikes: each sample, with probability
    ``probability``, plus or minus ``amplitude_a`` (A, the sign drawn too), from ``seed`` (a
    current sensor's glitches: interference, a corrupted reading)."""
    if not 0.0 <= probability <= 1.0:
        raise ValueError(f"probability: must be in [0, 1], got {probability!r}")
    rng = np.random.default_rng(seed)
    out = {}
    for m, t in rec.motors.items():
        hit = rng.random(t.current_a.size) < probability
        sign = rng.choice(np.array([-1.0, 1.0]), size=t.current_a.size)
        out[m] = t.current_a + np.where(hit, sign * amplitude_a, 0.0)
    return _with_currents(rec, out)


def wrap_angle(rec: Recording) -> Recording:
    """The encoder angle reported within one turn, ``[0, 2 pi)`` (a controller that wraps)."""
    motors = {
        m: dataclasses.replace(t, position_rad=np.mod(t.position_rad, 2.0 * math.pi))
        for m, t in rec.motors.items()
    }
    return dataclasses.replace(rec, motors=motors)


def _every(values: np.ndarray | None, factor: int) -> np.ndarray | None:
    return None if values is None else np.ascontiguousarray(values[::factor])


def decimate(rec: Recording, *, factor: int) -> Recording:
    """Every ``factor``-th sample (a logger ``factor`` times slower that takes the controller's
    value when it samples; no averaging), signals and ground truth alike."""
    if factor < 1:
        raise ValueError(f"factor: must be at least 1, got {factor!r}")
    motors = {
        m: MotorTrace(
            current_a=np.ascontiguousarray(t.current_a[::factor]),
            position_rad=np.ascontiguousarray(t.position_rad[::factor]),
            velocity_rad_s=np.ascontiguousarray(t.velocity_rad_s[::factor]),
            enabled=_every(t.enabled, factor),
            velocity_command_rad_s=_every(t.velocity_command_rad_s, factor),
        )
        for m, t in rec.motors.items()
    }
    return dataclasses.replace(
        rec,
        time_s=np.ascontiguousarray(rec.time_s[::factor]),
        sample_rate_hz=rec.sample_rate_hz / factor,
        motors=motors,
        contact={m: np.ascontiguousarray(c[::factor]) for m, c in rec.contact.items()},
        contact_probability={
            m: np.ascontiguousarray(p[::factor]) for m, p in rec.contact_probability.items()
        },
        ground_truth_contact={
            m: np.ascontiguousarray(c[::factor]) for m, c in rec.ground_truth_contact.items()
        },
        valid=_every(rec.valid, factor),
    )


@dataclasses.dataclass(frozen=True, slots=True)
class Perturbation:
    """One entry of :data:`PERTURBATIONS`.

    Attributes:
        name: a short key.
        description: what it does, in words.
        apply: ``(recording, current gain, seed) -> perturbed recording``.
    """

    name: str
    description: str
    apply: Callable[[Recording, float, int], Recording]


QUANTISATION_STEP_A = 0.005
"""Current resolution of the ``quantised`` perturbation, A (reported amperes). The magnitudes
below are chosen, not measured: each is a sensor effect a rover's controller plausibly has, at
a size where it matters against the simulator's 0.03 A noise and SCOUT's 0.05-1 A contact
currents (ERRATA scale check)."""
LOW_PASS_TIME_CONSTANT_S = 0.02
"""Time constant of the ``low-pass`` perturbation (a drive's averaged current), s."""
OFFSET_A = -0.3
"""Shift of the ``offset`` perturbation, A of winding current (times the run's current gain)."""
SPREAD_OFFSET_A = 0.1
"""Per-wheel offset bound of the ``wheel-spread`` perturbation, A of winding current (times the
run's current gain)."""
SPREAD_GAIN_FRACTION = 0.2
"""Per-wheel gain bound of the ``wheel-spread`` perturbation (dimensionless, +-)."""
RED_NOISE_STD_A = 0.03
"""Innovation standard deviation of the ``red-noise`` perturbation, A (reported amperes)."""
RED_NOISE_POLE = 0.8
"""Pole of the ``red-noise`` AR(1) process (dimensionless; correlation time ~4.5 samples)."""
SPIKE_AMPLITUDE_A = 0.5
"""Size of the ``spikes`` perturbation's glitches, A (reported amperes, the same at both gains:
the sensor's; half SCOUT's contact current at gain 1, five times it at gain 0.1)."""
SPIKE_PROBABILITY = 0.002
"""Fraction of the samples the ``spikes`` perturbation hits (one in 500: each wheel's current
glitches about every 5 s at 100 Hz)."""
FRICTION_A = 0.28
"""Extra Coulomb friction current of the ``friction`` perturbation, A of winding current (times
the run's current gain): four times SCOUT's motor no-load current (0.069 A, the maxon RE 40
datasheet, ``scout.toml``), so the drive's friction current is five times the motor's alone,
0.35 A, about a sixth of the peak gravity current at the nominal load (ERRATA scale check:
about 2 A). A gearbox's own no-load losses come on top of the motor's; the size is chosen, not
measured."""
DECIMATION = 2
"""The ``50Hz`` perturbation keeps every this-many-th sample (100 Hz -> 50 Hz)."""

PERTURBATIONS: tuple[Perturbation, ...] = (
    Perturbation("none", "the simulator's recording as it is", lambda r, g, s: r),
    Perturbation(
        "quantised-5mA",
        f"current reported in steps of {1e3 * QUANTISATION_STEP_A:g} mA",
        lambda r, g, s: quantise_current(r, step_a=QUANTISATION_STEP_A),
    ),
    Perturbation(
        "low-pass-20ms",
        f"current averaged by a first-order low-pass of {1e3 * LOW_PASS_TIME_CONSTANT_S:g} ms",
        lambda r, g, s: low_pass_current(r, time_constant_s=LOW_PASS_TIME_CONSTANT_S),
    ),
    Perturbation(
        "offset-0.3A",
        f"every current shifted by {OFFSET_A:g} A x gain",
        lambda r, g, s: offset_current(r, offset_a=OFFSET_A * g),
    ),
    Perturbation(
        "wheel-spread",
        f"each wheel its own offset (+-{SPREAD_OFFSET_A:g} A x gain) and gain "
        f"(+-{100 * SPREAD_GAIN_FRACTION:g} %)",
        lambda r, g, s: spread_sensors(
            r, offset_a=SPREAD_OFFSET_A * g, gain_fraction=SPREAD_GAIN_FRACTION, seed=s
        ),
    ),
    Perturbation(
        "red-noise",
        f"plus AR(1) noise, pole {RED_NOISE_POLE:g}, {RED_NOISE_STD_A:g} A innovations",
        lambda r, g, s: add_red_noise(r, std_a=RED_NOISE_STD_A, pole=RED_NOISE_POLE, seed=s),
    ),
    Perturbation(
        "spikes",
        f"isolated current spikes of +-{SPIKE_AMPLITUDE_A:g} A on {100 * SPIKE_PROBABILITY:g} % "
        "of the samples",
        lambda r, g, s: add_spikes(
            r, amplitude_a=SPIKE_AMPLITUDE_A, probability=SPIKE_PROBABILITY, seed=s
        ),
    ),
    Perturbation(
        "friction",
        f"a drive friction current of {FRICTION_A:g} A x gain more, in the direction of rotation",
        lambda r, g, s: add_friction(r, friction_a=FRICTION_A * g),
    ),
    Perturbation(
        "50Hz",
        "every second sample (a 50 Hz log)",
        lambda r, g, s: decimate(r, factor=DECIMATION),
    ),
    Perturbation(
        "wrapped-angle", "encoder angle wrapped to one turn", lambda r, g, s: wrap_angle(r)
    ),
)
"""What :func:`measure_robustness` applies, in order; ``"none"`` is the reference."""


def measure_robustness(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """Our detector, online, on the driving runs under every perturbation (module docstring)."""
    from rimless.sim import suite

    specs = [s for s in suite(quality.SUITE) if s.case in quality.DRIVING_CASES]
    if quick:
        specs = quality.quick_specs(specs, QUICK_RUNS)
    gains = quality.CURRENT_GAINS
    pools = {p.name: {f"{g:g}": quality.Pooled() for g in gains} for p in PERTURBATIONS}
    runs = quality.simulate_runs(specs, gains, progress=progress, label="robustness")
    for i, spec, params, gain, rec in runs:
        for j, pert in enumerate(PERTURBATIONS):
            changed = pert.apply(rec, gain, 1000 * i + j)
            res = detect(changed, method="ours", online=True, params=params)
            pools[pert.name][f"{gain:g}"].add(spec.name, changed, res.contact, res.probability)
    by_perturbation: dict[str, Any] = {}
    for pert in PERTURBATIONS:
        by_gain = {gain_key: pool.metrics() for gain_key, pool in pools[pert.name].items()}
        by_perturbation[pert.name] = {"description": pert.description, "by_gain": by_gain}
    data: dict[str, Any] = {
        "suite": quality.SUITE,
        "runs": len(specs),
        "cases": [s.name for s in specs],
        "current_gains": [f"{g:g}" for g in gains],
        "detector": "ours/online",
        "calibration": "self-calibration per recording (detect() without a calibration)",
        "perturbations": by_perturbation,
        "note": "sensor effects the simulator does not have; no targets",
    }
    return Section(name="robustness", status="measured", data=data, targets=())
