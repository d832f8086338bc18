"""Self-calibration: current scale and offset, friction and the wheels' angle references.

On a real rover none of them is known (ERRATA, scale check: the thesis measured about a tenth
of the physical current; an incremental encoder counts from power-up). :func:`calibrate` fits,
per wheel, the linear model of :mod:`rimless.detect.modelterms` to unlabelled recordings
(free-spin runs, driving runs, or both):

1. per recording, the contact state ``z``: our detector's offline decisions
   (:func:`rimless.detect.detect`, ``method="ours"``: scale-free, it needs no calibration), on
   the samples it decided on evidence; those of its warm-up's start prior and of a disabled
   drive are left out of the fit;
2. per recording, the angle reference ``delta`` (mod 2 pi / n) by a grid search: the ``delta``
   whose gravity term, with ``phi = position + delta`` and gated by ``z``, explains most
   variance (R^2). On a long recording (more than ``GRID_SUBSET_SAMPLES`` moving samples) the
   grid is scored on ``GRID_SUBSET_BLOCKS`` evenly spaced stretches of it, and the best grid
   point and its two neighbours are then scored on every sample; shorter recordings are
   scored whole;
3. per wheel over all recordings, offset, scale, Coulomb and viscous friction in two stages
   where the wheel was both in the air and on the ground (``TWO_STAGE_MIN_FRACTION`` of its
   samples each): offset, friction and inertia from the air samples alone, then the scale from
   the contact samples with them fixed (the inertia and gravity terms both scaled by it).
   Fitted together, the offset takes up whatever mean the model's static-load gravity term
   misses in motion: on the benchmark suite's driving runs the offset's error was a median
   0.75 A per unit gain with the contact state of step 1 taken from the Calculated rule's
   alternation (before 2026-12-25), 0.08 A in two stages (``docs/detection-log.md``,
   2026-12-25, 09:51 UTC). Otherwise (a synchronous gait always on the ground, a lifted rover)
   one least-squares fit, the scale from the gravity term's coefficient, or the inertia
   term's if the wheel never touched the ground. A friction term the recordings cannot tell
   from the offset is not
   fitted (0, and ``coulomb_identified`` / ``viscous_identified`` false; the offset then holds
   the constant part of the free current at the recorded speeds): Coulomb friction needs both
   directions of rotation (each in ``IDENTIFY_MIN_SIGN_FRACTION`` of the samples), viscous
   friction a spread of speeds (``IDENTIFY_MAX_VIF``). Fitted anyway, a wheel driven one way
   at one speed gave an offset of 2.7e5 A and a viscous friction of the opposite size that
   cancelled it at that speed and nowhere else. A wheel whose gravity term explains less than
   ``GRAVITY_MIN_SHARE`` of what the free model leaves is taken as never on the ground (a lifted
   rover) and fitted without it; its gain is the inertia term's if significant
   (``INERTIA_MIN_T``), else not identifiable (``gain_identified`` false).

:func:`fit_wheel` (the thesis detectors' online self-calibration from a wheel's first
samples, :mod:`rimless.detect.adaptive`) takes the contact state by alternation instead (three
rounds: samples where the fitted contact current, averaged over +-10 samples, is closer than
the fitted free current, the Calculated-Detection rule, eq. 3.32-3.33, on the calibrating fit,
count as contact) and fits in one stage.

The fit quality is the R^2 and the residual RMS per wheel.
"""

from __future__ import annotations

import math
import os
import tempfile
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np
import numpy.typing as npt
import tomli_w

from rimless._typing import BoolArray, FloatArray
from rimless.detect.modelterms import (
    friction_terms,
    model_terms,
    model_terms_columns_and_sign,
)
from rimless.detect.result import LAYER_HELD, LAYER_WARM_UP, DetectionResult
from rimless.errors import OutputExistsError, ParameterError, RimlessError
from rimless.params import Params
from rimless.recording import Recording
from rimless.signal import savgol_acceleration

__all__ = [
    "ANGLE_GRID_POINTS",
    "GRAVITY_MIN_SHARE",
    "GRID_SUBSET_BLOCKS",
    "GRID_SUBSET_SAMPLES",
    "IDENTIFY_MAX_VIF",
    "IDENTIFY_MIN_SIGN_FRACTION",
    "INERTIA_MIN_T",
    "TWO_STAGE_MIN_FRACTION",
    "Calibration",
    "CalibrationResult",
    "WheelCalibration",
    "calibrate",
    "calibrated_currents",
    "calibrated_currents_columns",
    "fit_wheel",
    "load_calibration",
    "save_calibration",
    "wheel_from_fit",
]

ANGLE_GRID_POINTS = 60
"""Grid of the angle-reference search over one spoke period (2 deg steps for n = 3)."""

GRID_SUBSET_SAMPLES = 20_000
"""Moving samples of one wheel above which the angle grid is scored on a subset (200 s at 100
Hz: dozens of spoke periods at any drive speed, ~300 x faster than scoring 10 hours whole)."""
GRID_SUBSET_BLOCKS = 20
"""Evenly spaced contiguous stretches the subset is made of (contiguous, so that a constant
drive speed cannot alias a stride onto a few spoke phases)."""

IDENTIFY_MIN_SIGN_FRACTION = 0.02
"""Coulomb friction is fitted only if each direction of rotation holds at least this fraction
of a wheel's fitted samples (one direction only: its sign column is the offset's)."""
IDENTIFY_MAX_VIF = 100.0
"""Viscous friction is fitted only if the speed column's variance inflation against the offset
(and Coulomb) columns, ``sum(w^2) / (residual sum of squares of w regressed on them)``, is at
most this: about a tenth of the speed's mean in spread; at one speed the column is a multiple
of the offset's and the fit trades one for the other without bound. 10 or 30 instead made the
gain's error on the benchmark suite's driving runs worse (median 0.288 -> 0.320 of the true
gain at current gain 1): there the speed column also carries the load's coupling with the
speed, and the fitted viscous friction can come out negative."""

GRAVITY_MIN_SHARE = 0.1
"""The contact-gated gravity term must explain at least this fraction of the variance the free
model leaves (its residual sum of squares), else the wheel is taken as never on the ground and
fitted without it: on a lifted rover the alternation labels noise as contact (about 40 % of the
samples) and the gravity coefficient, 0.01-0.05 of the true gain, is noise (the benchmark
suite's lifted runs: 2-3 % explained; its driving runs: 25-60 %). The two-stage fit
(:func:`_two_stage_fit`) asks the same of the gravity term alone over the contact samples'
current beyond the free model (our detector holding a lifted wheel in contact, on noise)."""
INERTIA_MIN_T = 3.0
"""Without contact the gain is the inertia term's coefficient if that is this many standard
errors above 0; else the gain is not identifiable (1, ``gain_identified`` false): a wheel in
the air barely accelerates against its own inertia, and its current is friction and offset."""

TWO_STAGE_MIN_FRACTION = 0.05
"""The two-stage fit of :func:`calibrate` (offset and friction from the air, then the gain from
the contact) needs this fraction of a wheel's samples in the air and in contact each; else the
joint fit (a synchronous gait always on the ground, a lifted rover)."""

_MOVING_RAD_S = 0.05  # samples slower than this carry no friction sign / angle information
_EM_ROUNDS = 3
_EM_HALF_WINDOW = 10


@dataclass(frozen=True, slots=True)
class WheelCalibration:
    """One wheel's calibration (in the recording's own current units).

    Attributes:
        gain: current scale g (recorded current per model ampere).
        offset_a: current offset o, A (recording units).
        coulomb_friction_nm: motor-side Coulomb friction, N m.
        viscous_friction_nm_s_per_rad: motor-side viscous friction per motor rad/s.
        angle_reference_rad: phi = position + this, mod 2 pi / n (of the last recording fitted).
        r_squared: fit quality, R^2 (NaN if unknown).
        residual_rms_a: residual RMS of the fit, A (recording units).
        contact_fraction: fraction of fitted samples classified as contact.
        n_samples: samples used.
        coulomb_identified: whether the recordings allowed Coulomb friction to be fitted (both
            directions of rotation); if not it is 0 and the offset holds its current.
        viscous_identified: whether they allowed viscous friction to be fitted (a spread of
            speeds); if not it is 0 and the offset holds its current at the recorded speeds.
        gain_identified: whether they allowed the gain to be fitted (contact, or a significant
            inertia current); if not it is 1, and the friction torques (current / gain) are in
            units of the unknown gain.
    """

    gain: float = 1.0
    offset_a: float = 0.0
    coulomb_friction_nm: float = 0.0
    viscous_friction_nm_s_per_rad: float = 0.0
    angle_reference_rad: float = 0.0
    r_squared: float = math.nan
    residual_rms_a: float = math.nan
    contact_fraction: float = math.nan
    n_samples: int = 0
    coulomb_identified: bool = True
    viscous_identified: bool = True
    gain_identified: bool = True


@dataclass(frozen=True, slots=True)
class Calibration:
    """Calibration of every wheel, and the angle references found per recording.

    Attributes:
        wheels: motor id -> its calibration.
        variant: the model variant the fit used.
        spoke_count: n of the parameter set used.
        angle_references: recording source -> motor id -> angle reference, rad.
    """

    wheels: Mapping[str, WheelCalibration]
    variant: str = "physical"
    spoke_count: int = 3
    angle_references: Mapping[str, Mapping[str, float]] = field(default_factory=dict)

    def angle_reference(self, motor_id: str, source: str | None = None) -> float | None:
        """The angle reference of a wheel for this recording, if the calibration knows it."""
        if source is not None and source in self.angle_references:
            refs = self.angle_references[source]
            if motor_id in refs:
                return float(refs[motor_id])
        return None


@dataclass(frozen=True, slots=True)
class CalibrationResult:
    """What :func:`calibrate` returns: the calibration and a printable summary."""

    calibration: Calibration
    sources: tuple[str, ...]

    def summary_lines(self) -> list[str]:
        """One line per wheel: gain, offset, friction (``-``: not identifiable from the
        recordings), R^2, residual RMS, contact fraction."""
        lines = [
            f"{'wheel':>5} {'gain':>8} {'offset_A':>9} {'coulomb_Nm':>10} {'visc':>9} "
            f"{'ref_deg':>7} {'R2':>6} {'rms_A':>8} {'contact':>7}"
        ]
        for mid, w in sorted(self.calibration.wheels.items()):
            coulomb = f"{w.coulomb_friction_nm:10.4g}" if w.coulomb_identified else f"{'-':>10}"
            visc = (
                f"{w.viscous_friction_nm_s_per_rad:9.2g}" if w.viscous_identified else f"{'-':>9}"
            )
            gain = f"{w.gain:8.4f}" if w.gain_identified else f"{'-':>8}"
            lines.append(
                f"{mid:>5} {gain} {w.offset_a:9.4f} {coulomb} {visc} "
                f"{math.degrees(w.angle_reference_rad):7.1f} {w.r_squared:6.3f} "
                f"{w.residual_rms_a:8.4f} {w.contact_fraction:7.2f}"
            )
        return lines


def calibrated_currents(
    params: Params,
    motor_id: str,
    wheel: WheelCalibration,
    *,
    angle_rad: FloatArray,
    velocity_rad_s: FloatArray,
    acceleration_rad_s2: FloatArray,
    variant: str = "physical",
) -> tuple[FloatArray, FloatArray]:
    """``(I_f, I_c)`` in the recording's current units, the calibration applied."""
    inertia, gravity = model_terms(
        params,
        motor_id,
        angle_rad=angle_rad,
        velocity_rad_s=velocity_rad_s,
        acceleration_rad_s2=acceleration_rad_s2,
        variant=variant,
    )
    sgn, w = friction_terms(velocity_rad_s)
    k_t = params.drive.torque_constant_nm_per_a
    iota = params.drive.gear_ratio
    k_c = wheel.gain * wheel.coulomb_friction_nm / k_t
    k_v = wheel.gain * wheel.viscous_friction_nm_s_per_rad * iota / k_t
    free = wheel.offset_a + wheel.gain * inertia + k_c * sgn + k_v * w
    return free, free + wheel.gain * gravity


def calibrated_currents_columns(
    params: Params,
    motor_ids: Sequence[str],
    wheels: Sequence[WheelCalibration],
    *,
    angle_rad: FloatArray,
    velocity_rad_s: FloatArray,
    acceleration_rad_s2: FloatArray,
    variant: str = "physical",
) -> tuple[FloatArray, FloatArray]:
    """:func:`calibrated_currents` of every motor at once: arrays of shape (samples, motors).

    One model evaluation over all columns (wheel loads and calibrations broadcast along the
    motors); column ``j`` is bit for bit ``calibrated_currents`` of ``motor_ids[j]``.
    """
    if len(motor_ids) != len(wheels):
        raise ValueError(f"{len(motor_ids)} motor ids but {len(wheels)} calibrations")
    inertia, gravity, sgn = model_terms_columns_and_sign(
        params,
        motor_ids,
        angle_rad=angle_rad,
        velocity_rad_s=velocity_rad_s,
        acceleration_rad_s2=acceleration_rad_s2,
        variant=variant,
    )
    w = np.asarray(velocity_rad_s, dtype=np.float64)
    k_t = params.drive.torque_constant_nm_per_a
    iota = params.drive.gear_ratio
    gain = np.array([x.gain for x in wheels])
    offset = np.array([x.offset_a for x in wheels])
    k_c = np.array([x.gain * x.coulomb_friction_nm / k_t for x in wheels])
    k_v = np.array([x.gain * x.viscous_friction_nm_s_per_rad * iota / k_t for x in wheels])
    if inertia.shape != np.broadcast_shapes(inertia.shape, gain.shape, w.shape):
        free = offset + gain * inertia + k_c * sgn + k_v * w
        return free, free + gain * gravity
    # offset + gain I_inertia + k_c sgn + k_v w, left to right, in place on fresh arrays
    free = np.multiply(gain, inertia, out=inertia)
    free += offset
    term = np.multiply(k_c, sgn)
    free += term
    free += np.multiply(k_v, w, out=term)
    contact = np.multiply(gain, gravity, out=gravity)
    contact += free
    return free, contact


@dataclass(slots=True)
class _Segment:
    current: FloatArray
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray
    source: str
    contact: BoolArray | None = None  # our detector's decision per sample, if known


def _r2(y: FloatArray, resid: FloatArray) -> float:
    ss = float(np.sum((y - y.mean()) ** 2))
    return 1.0 - float(np.sum(resid**2)) / ss if ss > 0 else math.nan


def _design(
    params: Params, motor_id: str, seg: _Segment, delta: float, variant: str
) -> tuple[FloatArray, FloatArray]:
    inertia, gravity = model_terms(
        params,
        motor_id,
        angle_rad=seg.position + delta,
        velocity_rad_s=seg.velocity,
        acceleration_rad_s2=seg.acceleration,
        variant=variant,
    )
    sgn, w = friction_terms(seg.velocity)
    free = np.column_stack([np.ones_like(w), sgn, w, inertia])
    return free, gravity


def _fit(y: FloatArray, X: FloatArray) -> tuple[FloatArray, FloatArray]:
    # columns scaled to unit RMS so that lstsq's rank cut treats them alike
    scale = np.sqrt(np.mean(X**2, axis=0))
    scale[scale == 0] = 1.0
    beta, *_ = np.linalg.lstsq(X / scale, y, rcond=1e-8)
    beta = beta / scale
    return beta, y - X @ beta


def _identifiable(X: FloatArray) -> tuple[bool, bool]:
    """Whether the Coulomb (column 1) and viscous (column 2) friction of a design are
    identifiable from the offset (column 0): module constants ``IDENTIFY_*``."""
    sgn = X[:, 1]
    if sgn.size == 0:
        return False, False
    coulomb = min(float(np.mean(sgn > 0)), float(np.mean(sgn < 0))) >= IDENTIFY_MIN_SIGN_FRACTION
    others = X[:, :2] if coulomb else X[:, :1]
    w = X[:, 2]
    coef, *_ = np.linalg.lstsq(others, w, rcond=None)
    ss_res = float(np.sum((w - others @ coef) ** 2))
    viscous = ss_res > 0.0 and float(np.sum(w * w)) <= IDENTIFY_MAX_VIF * ss_res
    return coulomb, viscous


def _fit_columns(
    y: FloatArray, X: FloatArray, *, coulomb: bool, viscous: bool
) -> tuple[FloatArray, FloatArray]:
    """:func:`_fit` without the friction columns not identified (their coefficients 0)."""
    keep = [0, 3, 4]
    if coulomb:
        keep.append(1)
    if viscous:
        keep.append(2)
    keep.sort()
    fitted, resid = _fit(y, X[:, keep])
    beta = np.zeros(X.shape[1])
    beta[keep] = fitted
    return beta, resid


def _two_stage_fit(y: FloatArray, X: FloatArray) -> tuple[FloatArray, bool, bool] | None:
    """Offset, friction and inertia from the air samples (the gravity column 0) alone, then the
    gain from the contact samples with offset and friction fixed, the inertia and gravity terms
    both scaled by it: (beta, Coulomb and viscous friction identified), or None where either
    set holds less than ``TWO_STAGE_MIN_FRACTION`` of the samples, the gain comes out <= 0 or
    the gravity term alone explains less than ``GRAVITY_MIN_SHARE`` of the contact samples'
    current beyond the free model.
    Fitted together, the offset takes up whatever mean the model's static-load gravity term
    misses in motion (on the benchmark suite's driving runs its error was a median 0.75 A per
    unit gain; from the air alone 0.07 A)."""
    air = X[:, 4] == 0
    n_air = int(np.count_nonzero(air))
    least = max(TWO_STAGE_MIN_FRACTION * X.shape[0], 20.0)
    if n_air < least or X.shape[0] - n_air < least:
        return None
    coulomb, viscous = _identifiable(X[air])
    keep = [0, 3, *([1] if coulomb else []), *([2] if viscous else [])]
    fitted, _ = _fit(y[air], X[air][:, keep])
    beta = np.zeros(X.shape[1])
    beta[keep] = fitted
    contact = ~air
    rest = y[contact] - X[contact][:, :3] @ beta[:3]
    shape = X[contact, 3] + X[contact, 4]
    norm = float(shape @ shape)
    gain = float(shape @ rest) / norm if norm > 0.0 else 0.0
    if not gain > 0.0:
        return None
    # (nor where the gravity term alone explains less than GRAVITY_MIN_SHARE of the contact
    # samples' current beyond the free model: the few samples our detector holds in contact
    # on a lifted rover are its warm-up's start, where the current is the rotor's inertia)
    gravity = X[contact, 4]
    g2 = float(gravity @ gravity)
    alone = float(gravity @ rest) / g2 if g2 > 0.0 else 0.0
    left = float(rest @ rest)
    spread = rest - alone * gravity
    if not alone > 0.0 or left - float(spread @ spread) < GRAVITY_MIN_SHARE * left:
        return None
    beta[3] = beta[4] = gain
    return beta, coulomb, viscous


def _final_fit(
    y: FloatArray, X: FloatArray, *, two_stage: bool = False
) -> tuple[FloatArray, FloatArray, FloatArray, bool, bool]:
    """The final fit: with ``two_stage``, :func:`_two_stage_fit` where it applies; else only
    the friction terms the data identify (:func:`_identifiable`), and again without the gravity
    column if it explains less than ``GRAVITY_MIN_SHARE`` of what the free model leaves: (beta,
    residual, the design used, Coulomb and viscous friction identified)."""
    staged = _two_stage_fit(y, X) if two_stage else None
    if staged is not None:
        beta, coulomb, viscous = staged
        return beta, y - X @ beta, X, coulomb, viscous
    coulomb, viscous = _identifiable(X)
    beta, resid = _fit_columns(y, X, coulomb=coulomb, viscous=viscous)
    if not np.any(X[:, 4] != 0):
        return beta, resid, X, coulomb, viscous
    free_x = X.copy()
    free_x[:, 4] = 0.0
    f_beta, f_resid = _fit_columns(y, free_x, coulomb=coulomb, viscous=viscous)
    left = float(np.sum(f_resid**2))
    if left > 0.0 and left - float(np.sum(resid**2)) < GRAVITY_MIN_SHARE * left:
        return f_beta, f_resid, free_x, coulomb, viscous
    return beta, resid, X, coulomb, viscous


def _inertia_t(X: FloatArray, resid: FloatArray, beta: FloatArray) -> float:
    """The inertia coefficient (column 3) over its standard error (0 if it has none)."""
    dof = X.shape[0] - X.shape[1]
    if dof <= 0:
        return 0.0
    s2 = float(np.sum(resid**2)) / dof
    var = s2 * float(np.linalg.pinv(X.T @ X)[3, 3])
    return float(beta[3]) / math.sqrt(var) if var > 0.0 else 0.0


def _moving_mean(x: FloatArray, half: int) -> FloatArray:
    c = np.concatenate([[0.0], np.cumsum(x)])
    n = x.size
    i = np.arange(n)
    lo = np.maximum(i - half, 0)
    hi = np.minimum(i + half + 1, n)
    return np.asarray((c[hi] - c[lo]) / (hi - lo), dtype=np.float64)


def _contact_state(
    y: FloatArray, free: FloatArray, gravity: FloatArray, beta: FloatArray
) -> BoolArray:
    f = free @ beta[:4]
    c = f + beta[4] * gravity
    score = _moving_mean(np.abs(y - f) - np.abs(y - c), _EM_HALF_WINDOW)
    return np.asarray(score > 0, dtype=bool)


def _grid_scores(
    params: Params, motor_id: str, seg: _Segment, deltas: FloatArray, variant: str
) -> FloatArray:
    """R^2 of the fit with the gravity term at each ``delta`` (-inf where its gain is <= 0);
    the gravity term gated by the segment's contact decisions if it has them."""
    y = seg.current
    out = np.full(deltas.shape, -math.inf)
    for i, delta in enumerate(deltas):
        free, gravity = _design(params, motor_id, seg, float(delta), variant)
        if seg.contact is not None:
            gravity = gravity * seg.contact
        beta, resid = _fit(y, np.column_stack([free, gravity]))
        r2 = _r2(y, resid)
        if beta[4] > 0 and not math.isnan(r2):
            out[i] = r2
    return out


def _subset(seg: _Segment) -> _Segment:
    """``GRID_SUBSET_BLOCKS`` evenly spaced stretches, ``GRID_SUBSET_SAMPLES`` in all."""
    size = seg.current.size
    length = GRID_SUBSET_SAMPLES // GRID_SUBSET_BLOCKS
    starts = np.linspace(0, size - length, GRID_SUBSET_BLOCKS).round().astype(np.int64)
    idx = (starts[:, None] + np.arange(length)).reshape(-1)
    return _Segment(
        current=seg.current[idx],
        position=seg.position[idx],
        velocity=seg.velocity[idx],
        acceleration=seg.acceleration[idx],
        source=seg.source,
        contact=None if seg.contact is None else seg.contact[idx],
    )


def _best(scores: FloatArray, deltas: FloatArray) -> tuple[float, float]:
    """The first maximum's (R^2, delta); (-inf, 0) if no delta gave a positive gain."""
    if not np.any(np.isfinite(scores)):
        return -math.inf, 0.0
    i = int(np.argmax(scores))
    return float(scores[i]), float(deltas[i])


def _fit_segment(
    params: Params, motor_id: str, seg: _Segment, variant: str, n: int
) -> tuple[float, BoolArray]:
    """Angle reference and contact state of one wheel in one recording."""
    y = seg.current
    grid: FloatArray = np.arange(ANGLE_GRID_POINTS, dtype=np.float64) * (
        2.0 * math.pi / n / ANGLE_GRID_POINTS
    )
    if y.size <= GRID_SUBSET_SAMPLES:
        best = _best(_grid_scores(params, motor_id, seg, grid, variant), grid)
    else:
        coarse = _grid_scores(params, motor_id, _subset(seg), grid, variant)
        if np.any(np.isfinite(coarse)):
            i = int(np.argmax(coarse))
            near: FloatArray = np.sort(
                grid[[(i - 1) % grid.size, i, (i + 1) % grid.size]]
            )  # grid order, so that ties resolve as in the full grid
            best = _best(_grid_scores(params, motor_id, seg, near, variant), near)
        else:
            best = (-math.inf, 0.0)
    delta = best[1]
    if seg.contact is not None:
        # (our detector's decisions: no alternation; none at all if no angle gave a gain)
        return delta, seg.contact if best[0] > -math.inf else np.zeros(y.shape, dtype=bool)
    free, gravity = _design(params, motor_id, seg, delta, variant)
    z = np.ones(y.shape, dtype=bool)
    if best[0] == -math.inf:
        return delta, np.zeros(y.shape, dtype=bool)
    for _ in range(_EM_ROUNDS):
        beta, _ = _fit(y, np.column_stack([free, gravity * z]))
        if beta[4] <= 0:
            return delta, np.zeros(y.shape, dtype=bool)
        z = _contact_state(y, free, gravity, beta)
    return delta, z


def _decided(result: DetectionResult) -> dict[str, tuple[BoolArray, BoolArray]]:
    # per wheel: our detector's decisions, and where it decided them on evidence (not the
    # warm-up's start prior, nor a disabled drive's held state)
    out = {}
    for mid, decision in result.contact.items():
        layer = result.traces[mid].layer
        evidence = np.ones(len(decision), dtype=bool)
        if layer is not None:
            evidence = (layer != LAYER_WARM_UP) & (layer != LAYER_HELD)
        out[mid] = (np.asarray(decision, dtype=bool), evidence)
    return out


def _segments(
    recording: Recording,
    motor_id: str,
    contact: npt.ArrayLike | None = None,
    evidence: npt.ArrayLike | None = None,
) -> _Segment | None:
    # the wheel's moving observable samples (of those in `evidence`, if given), with `contact`
    # (per sample of the recording) on them if given
    trace = recording.motors[motor_id]
    dt = 1.0 / recording.sample_rate_hz
    acc = savgol_acceleration(trace.velocity_rad_s, delta_s=dt)
    mask = recording.observable(motor_id) & (np.abs(trace.velocity_rad_s) > _MOVING_RAD_S)
    if evidence is not None:
        mask &= np.asarray(evidence, dtype=bool)
    if recording.valid is not None:
        mask &= recording.valid
    if np.count_nonzero(mask) < 20:
        return None
    return _Segment(
        current=trace.current_a[mask],
        position=trace.position_rad[mask],
        velocity=trace.velocity_rad_s[mask],
        acceleration=acc[mask],
        source=recording.source,
        contact=None if contact is None else np.asarray(contact, dtype=bool)[mask],
    )


def wheel_from_fit(
    params: Params,
    beta: FloatArray,
    X: FloatArray,
    y: FloatArray,
    resid: FloatArray,
    *,
    angle_reference_rad: float,
    coulomb_identified: bool = True,
    viscous_identified: bool = True,
) -> WheelCalibration:
    """The wheel's calibration from the fit ``y ~ X beta`` (columns: offset, Coulomb sign,
    velocity, inertia current, contact-gated gravity current; step 3 of the module docstring).

    The gain is the gravity term's coefficient if positive and the wheel touched the ground in
    over 5 % of the samples, else the inertia term's if ``INERTIA_MIN_T`` standard errors above
    0, else 1 (not identified)."""
    k_t = params.drive.torque_constant_nm_per_a
    iota = params.drive.gear_ratio
    contact_fraction = float(np.mean(X[:, 4] != 0)) if X.shape[0] else 0.0
    gain_identified = True
    if beta[4] > 0 and contact_fraction > 0.05:
        gain = float(beta[4])
    elif np.std(X[:, 3]) > 0 and _inertia_t(X, resid, beta) >= INERTIA_MIN_T:
        gain = float(beta[3])
    else:
        gain = 1.0
        gain_identified = False
    return WheelCalibration(
        gain=gain,
        offset_a=float(beta[0]),
        coulomb_friction_nm=float(beta[1]) * k_t / gain,
        viscous_friction_nm_s_per_rad=float(beta[2]) * k_t / (gain * iota),
        angle_reference_rad=angle_reference_rad,
        r_squared=_r2(y, resid),
        residual_rms_a=float(np.sqrt(np.mean(resid**2))),
        contact_fraction=contact_fraction,
        n_samples=int(y.size),
        coulomb_identified=coulomb_identified,
        viscous_identified=viscous_identified,
        gain_identified=gain_identified,
    )


def _final_wheel(
    params: Params,
    y: FloatArray,
    X: FloatArray,
    *,
    angle_reference_rad: float,
    two_stage: bool = False,
) -> tuple[WheelCalibration, FloatArray]:
    """The wheel's calibration from the final fit (:func:`_final_fit`) of ``y`` on the design
    ``X``, and the design that fit used."""
    beta, resid, used, coulomb, viscous = _final_fit(y, X, two_stage=two_stage)
    wheel = wheel_from_fit(
        params,
        beta,
        used,
        y,
        resid,
        angle_reference_rad=angle_reference_rad,
        coulomb_identified=coulomb,
        viscous_identified=viscous,
    )
    return wheel, used


def fit_wheel(
    params: Params,
    motor_id: str,
    *,
    current_a: FloatArray,
    position_rad: FloatArray,
    velocity_rad_s: FloatArray,
    acceleration_rad_s2: FloatArray,
    variant: str = "physical",
) -> tuple[WheelCalibration, FloatArray]:
    """Steps 1-3 of the module docstring on one wheel's moving samples of one recording.

    Returns the calibration (its ``angle_reference_rad`` is the fitted one) and the design
    matrix of the final fit (columns as in :func:`wheel_from_fit`).
    """
    seg = _Segment(current_a, position_rad, velocity_rad_s, acceleration_rad_s2, "")
    delta, z = _fit_segment(params, motor_id, seg, variant, params.geometry.spoke_count)
    free, gravity = _design(params, motor_id, seg, delta, variant)
    return _final_wheel(
        params, current_a, np.column_stack([free, gravity * z]), angle_reference_rad=delta
    )


def calibrate(
    recordings: Sequence[Recording], *, params: Params, variant: str = "physical"
) -> CalibrationResult:
    """Fit gain, offset, friction and angle references of every wheel (module docstring)."""
    if not recordings:
        raise RimlessError("calibrate: no recordings")
    # (imported here: rimless.detect.api calls calibrate for the thesis detectors)
    from rimless.detect.api import detect

    n = params.geometry.spoke_count
    ids = sorted({mid for rec in recordings for mid in rec.motor_ids})
    # the contact state: our detector's offline decisions (scale-free, it needs no calibration),
    # on the samples it decided on evidence (not its warm-up's start prior, nor a disabled
    # drive's held state: those samples are left out)
    contact = [_decided(detect(rec, method="ours", params=params)) for rec in recordings]
    wheels: dict[str, WheelCalibration] = {}
    refs: dict[str, dict[str, float]] = {}
    for mid in ids:
        ys: list[FloatArray] = []
        Xs: list[FloatArray] = []
        last_ref = 0.0
        for rec, decided in zip(recordings, contact, strict=True):
            if mid not in rec.motors:
                continue
            seg = _segments(rec, mid, *decided[mid])
            if seg is None:
                continue
            delta, z = _fit_segment(params, mid, seg, variant, n)
            refs.setdefault(rec.source, {})[mid] = delta
            last_ref = delta
            free, gravity = _design(params, mid, seg, delta, variant)
            ys.append(seg.current)
            Xs.append(np.column_stack([free, gravity * z]))
        if not ys:
            # no moving sample: nothing is identified
            wheels[mid] = WheelCalibration(
                coulomb_identified=False, viscous_identified=False, gain_identified=False
            )
            continue
        y = np.concatenate(ys)
        X = np.concatenate(Xs)
        wheels[mid] = _final_wheel(params, y, X, angle_reference_rad=last_ref, two_stage=True)[0]
    calibration = Calibration(
        wheels=MappingProxyType(wheels),
        variant=variant,
        spoke_count=n,
        angle_references=MappingProxyType({k: MappingProxyType(v) for k, v in refs.items()}),
    )
    return CalibrationResult(
        calibration=calibration, sources=tuple(rec.source for rec in recordings)
    )


_WHEEL_KEYS = set(WheelCalibration.__dataclass_fields__)


def calibration_to_mapping(calibration: Calibration) -> dict[str, Any]:
    """Plain data for TOML (NaN written as the string "nan")."""

    def clean(v: object) -> object:
        return "nan" if isinstance(v, float) and math.isnan(v) else v

    return {
        "variant": calibration.variant,
        "spoke_count": calibration.spoke_count,
        "wheels": {
            mid: {k: clean(getattr(w, k)) for k in sorted(_WHEEL_KEYS)}
            for mid, w in sorted(calibration.wheels.items())
        },
        "angle_references": {
            src: dict(sorted(v.items())) for src, v in sorted(calibration.angle_references.items())
        },
    }


def save_calibration(
    path: str | os.PathLike[str], calibration: Calibration, *, force: bool
) -> None:
    """Write a calibration as TOML, atomically; an existing file only with ``force``."""
    target = Path(path)
    if target.exists() and not force:
        raise OutputExistsError(f"{target}: exists; pass --force to overwrite it")
    if not target.parent.is_dir():
        raise RimlessError(f"{target}: the directory {target.parent} does not exist")
    text = tomli_w.dumps(calibration_to_mapping(calibration))
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        # (mkstemp creates the file owner-only; a calibration is shared like the other outputs,
        # which rimless.report.html and rimless.analyze.campaign write 0o644 as well)
        os.chmod(tmp, 0o644)
        os.replace(tmp, target)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_calibration(path: str | os.PathLike[str]) -> Calibration:
    """Read a calibration TOML written by :func:`save_calibration`."""
    source = str(path)
    try:
        data = tomllib.loads(Path(path).read_text("utf-8"))
    except OSError as exc:
        raise ParameterError(f"{source}: cannot read: {exc.strerror or exc}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ParameterError(f"{source}: not valid TOML: {exc}") from None
    wheels_raw = data.get("wheels")
    if not isinstance(wheels_raw, Mapping) or not wheels_raw:
        raise ParameterError(f"{source}: wheels: missing table")
    wheels: dict[str, WheelCalibration] = {}
    for mid, table in wheels_raw.items():
        if not isinstance(table, Mapping):
            raise ParameterError(f"{source}: wheels.{mid}: must be a table")
        bad = sorted(set(table) - _WHEEL_KEYS)
        if bad:
            raise ParameterError(f"{source}: wheels.{mid}.{bad[0]}: unknown key")
        kwargs: dict[str, Any] = {}
        for key, value in table.items():
            if key in ("coulomb_identified", "viscous_identified", "gain_identified"):
                if not isinstance(value, bool):
                    raise ParameterError(f"{source}: wheels.{mid}.{key}: must be true or false")
                kwargs[key] = value
                continue
            if key == "n_samples":
                if not isinstance(value, int) or isinstance(value, bool):
                    raise ParameterError(f"{source}: wheels.{mid}.{key}: must be an integer")
                kwargs[key] = value
                continue
            if value == "nan":
                kwargs[key] = math.nan
            elif isinstance(value, int | float) and not isinstance(value, bool):
                kwargs[key] = float(value)
            else:
                raise ParameterError(f"{source}: wheels.{mid}.{key}: must be a number")
        if "gain" in kwargs and not kwargs["gain"] > 0:
            raise ParameterError(f"{source}: wheels.{mid}.gain: must be > 0")
        wheels[str(mid)] = WheelCalibration(**kwargs)
    refs_raw = data.get("angle_references", {})
    if not isinstance(refs_raw, Mapping):
        raise ParameterError(f"{source}: angle_references: must be a table")
    refs: dict[str, Mapping[str, float]] = {}
    for src, table in refs_raw.items():
        if not isinstance(table, Mapping) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in table.values()
        ):
            raise ParameterError(f"{source}: angle_references.{src}: must be a table of numbers")
        refs[str(src)] = MappingProxyType({str(k): float(v) for k, v in table.items()})
    variant = data.get("variant", "physical")
    spoke_count = data.get("spoke_count", 3)
    if variant not in ("physical", "thesis"):
        raise ParameterError(f"{source}: variant: must be 'physical' or 'thesis'")
    if not isinstance(spoke_count, int) or isinstance(spoke_count, bool) or spoke_count < 2:
        raise ParameterError(f"{source}: spoke_count: must be an integer >= 2")
    return Calibration(
        wheels=MappingProxyType(wheels),
        variant=variant,
        spoke_count=spoke_count,
        angle_references=MappingProxyType(refs),
    )
