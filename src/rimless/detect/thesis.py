"""The thesis's detectors: Static-Detection (eq. 4.2) and Calculated-Detection (eq. 3.32-3.33).

Both run on the Savitzky-Golay-filtered current (order 4, window 51, sect. 4.3.2) and end in the
short-contact filter (sect. 4.1.2, fig. 4.1). The chain, per motor:

1. front end: SG-smoothed current, velocity and acceleration (SG first derivative of the
   velocity: the filtered form of eq. 4.1), the model's I_f and I_c with the calibration
   applied (:func:`~rimless.detect.calibration.calibrated_currents`). Offline the SG filter is
   centred (:func:`rimless.signal.savgol_smooth`); online it is
   :class:`rimless.signal.StreamingSavgol` evaluated at the window centre: 25 samples late
   (250 ms at 100 Hz, ERRATA 9).
2. decision core (:class:`StaticCore`, delay 0; :class:`CalculatedCore`, delay ``h_t``).
3. :class:`~rimless.detect.shortcontact.ShortContactFilter` (delay ``t_v - 1``).

Steps 2-3 are one streaming object (:class:`ThesisBackEnd`) that the offline form runs over
the whole recording and the online form chunk by chunk.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from rimless._typing import BoolArray, FloatArray, UInt8Array
from rimless.detect.calibration import WheelCalibration, calibrated_currents_columns
from rimless.detect.modelterms import ColumnModel, model_terms_columns
from rimless.detect.shortcontact import ShortContactFilter, short_contact_filter
from rimless.detect.stream import DelayLine, StreamInput, StreamOutput
from rimless.params import Params
from rimless.signal import (
    StreamingSavgol,
    savgol_delay_samples,
    savgol_smooth_blocks,
    savgol_smooth_many,
)

if TYPE_CHECKING:
    from rimless.detect.adaptive import OnlineCalibrator

__all__ = [
    "OFFLINE_MAX_THREADS",
    "OFFLINE_THREAD_ROWS",
    "CalculatedCore",
    "StaticCore",
    "ThesisBackEnd",
    "ThesisFrontEnd",
    "ThesisSettings",
    "offline_threads",
    "static_bounds",
    "window_sums",
]


@dataclass(frozen=True, slots=True)
class ThesisSettings:
    """Settings of the thesis detectors (samples at the recording's rate).

    The thesis prints no values for h_t, c_t, t_v or the tube; these defaults are ours:
    ``horizon_samples`` h_t = 10 (100 ms at 100 Hz, eq. 3.32), ``contact_threshold_samples``
    c_t = 10 and ``verification_samples`` t_v = 10 (fig. 4.1: contacts shorter than 100 ms
    are unrealistic at the thesis's 2 rad/s, where a spoke takes 1 s), and the Static tube's
    half-width, ``static_half_width`` = 0.5 of the calibrated peak gravity current around
    the calibrated free current at the recording's median speed.

    Online self-calibration (:class:`~rimless.detect.adaptive.OnlineCalibrator`, ours too):
    a wheel starts deciding once it has ``warmup_samples`` = 100 moving samples (1 s at
    100 Hz) and has turned at least one spoke period; the calibration is then refit every
    ``adapt_block_samples`` = 50 samples by least squares whose past weighs half after
    ``adapt_half_life_samples`` = 3000 samples (30 s at 100 Hz: about 30 spokes at the
    thesis's 2 rad/s, slow beside a contact, fast beside a change of load or battery).
    """

    window: int = 51
    order: int = 4
    horizon_samples: int = 10
    contact_threshold_samples: int = 10
    verification_samples: int = 10
    static_half_width: float = 0.5
    warmup_samples: int = 100
    adapt_block_samples: int = 50
    adapt_half_life_samples: int = 3000


def static_bounds(
    params: Params,
    motor_ids: Sequence[str],
    wheels: Sequence[WheelCalibration],
    *,
    typical_velocity_rad_s: FloatArray,
    variant: str,
    half_width: float,
) -> tuple[FloatArray, FloatArray]:
    """The Static-Detection tube ``(b_l, b_u)`` per motor (eq. 4.2), see :class:`ThesisSettings`."""
    m = len(motor_ids)
    n = params.geometry.spoke_count
    v = np.asarray(typical_velocity_rad_s, dtype=np.float64).reshape(m)
    v = np.where(np.abs(v) > 1e-3, v, 1.0)[None, :]
    phi = np.full((1, m), math.pi - math.pi / n + 1e-6)  # psi just after touchdown: peak
    zero = np.zeros((1, m))
    free, _contact = calibrated_currents_columns(
        params,
        motor_ids,
        wheels,
        angle_rad=phi,
        velocity_rad_s=v,
        acceleration_rad_s2=zero,
        variant=variant,
    )
    _, grav = model_terms_columns(
        params,
        motor_ids,
        angle_rad=phi,
        velocity_rad_s=v,
        acceleration_rad_s2=zero,
        variant=variant,
    )
    gain = np.array([w.gain for w in wheels])
    width = half_width * np.abs(grav[0]) * gain
    return free[0] - width, free[0] + width


class StaticCore:
    """Eq. 4.2: contact where the filtered current leaves the tube ``(b_l, b_u)``. Delay 0."""

    delay_samples = 0

    def __init__(self, lower_a: FloatArray, upper_a: FloatArray) -> None:
        self.lower_a = np.asarray(lower_a, dtype=np.float64)
        self.upper_a = np.asarray(upper_a, dtype=np.float64)

    def process(
        self,
        current: FloatArray,
        free: FloatArray,
        contact: FloatArray,
        *,
        lower_a: FloatArray | None = None,
        upper_a: FloatArray | None = None,
    ) -> UInt8Array:
        """One decision per row; ``lower_a``/``upper_a`` (per row) replace the fixed tube."""
        del free, contact
        lo = self.lower_a if lower_a is None else lower_a
        hi = self.upper_a if upper_a is None else upper_a
        return ((current <= lo) | (current >= hi)).astype(np.uint8)

    def flush(self, motors: int) -> UInt8Array:
        """Nothing is held."""
        return np.zeros((0, motors), dtype=np.uint8)


def window_sums(x: FloatArray, width: int) -> FloatArray:
    """Sums of ``width`` consecutive rows, ``out[i] = x[i] + ... + x[i + width - 1]``.

    A fixed tree of additions (partial sums over 1, 2, 4, ... rows, then the binary digits of
    ``width``, largest first): about ``2 log2(width)`` passes instead of ``width``, and the
    same additions for a window whatever array it sits in, so a stream cut anywhere gives the
    same sums. Agrees with a sequential sum to rounding (a few ulp of the window's terms).
    """
    n = x.shape[0] - width + 1
    if width < 1:
        raise ValueError(f"width must be >= 1, got {width}")
    if n <= 0:
        return np.zeros((0, *x.shape[1:]), dtype=np.float64)
    powers: list[FloatArray] = [np.asarray(x, dtype=np.float64)]
    p = 1
    while 2 * p <= width:
        prev = powers[-1]
        powers.append(prev[:-p] + prev[p:])
        p *= 2
    out: FloatArray | None = None
    offset = 0
    for k in range(len(powers) - 1, -1, -1):
        size = 1 << k
        if width & size:
            part = powers[k][offset : offset + n]
            out = part.copy() if out is None else np.add(out, part, out=out)
            offset += size
    assert out is not None
    return out


_CORE_BLOCK_ROWS = 8192  # rows per block of the offline window sums (cache-sized)


class CalculatedCore:
    """Eq. 3.32-3.33 over the horizon ``[t - h_t, t + h_t]``; the decision lags by ``h_t``.

    C = 1 iff ``sum |I_r - I_f| >= sum |I_r - I_c|`` over the window (the factor 1/(2 h_t) of
    both means cancels). The stream is extended by its first and last values (nearest) at
    the ends. Each window sum is the same fixed tree of additions over the same samples
    whatever the chunking (:func:`window_sums`), so chunked and whole input give identical
    decisions.
    """

    def __init__(self, horizon_samples: int) -> None:
        if horizon_samples < 0:
            raise ValueError(f"horizon_samples must be >= 0, got {horizon_samples}")
        self.h = int(horizon_samples)
        self.delay_samples = self.h
        self._hist: FloatArray | None = None

    def process(self, current: FloatArray, free: FloatArray, contact: FloatArray) -> UInt8Array:
        """Next rows in; row k decides sample k - h_t (0 before the first)."""
        m = current.shape[0]
        out = np.zeros(current.shape, dtype=np.uint8)
        if m == 0:
            return out
        h = self.h
        if self._hist is None:
            first = np.abs(current[:1] - free[:1]) - np.abs(current[:1] - contact[:1])
            self._hist = np.repeat(first, h, axis=0)
        # ext = [history, |I_r - I_f| - |I_r - I_c|], the differences written in place
        ext = np.empty((self._hist.shape[0] + m, *current.shape[1:]))
        k = self._hist.shape[0]
        ext[:k] = self._hist
        d = np.subtract(current, free, out=ext[k:])
        np.abs(d, out=d)
        term = current - contact
        d -= np.abs(term, out=term)
        width = 2 * h + 1
        count = ext.shape[0] - width + 1
        # row blocks: each window's sum is the same tree of additions (window_sums)
        for a in range(0, max(count, 0), _CORE_BLOCK_ROWS):
            b = min(count, a + _CORE_BLOCK_ROWS)
            out[m - count + a : m - count + b] = window_sums(ext[a : b + width - 1], width) >= 0.0
        self._hist = ext[max(ext.shape[0] - 2 * h, 0) :].copy()
        return out

    def flush(self, motors: int) -> UInt8Array:
        """Decisions about the last ``h_t`` samples (the end extended by its last value)."""
        if self._hist is None or self.h == 0:
            return np.zeros((0, motors), dtype=np.uint8)
        hist = self._hist
        pad = np.repeat(hist[-1:], self.h, axis=0)
        ext = np.concatenate([hist, pad], axis=0)
        width = 2 * self.h + 1
        count = ext.shape[0] - width + 1
        n_pending = min(self.h, hist.shape[0])
        if count <= 0:
            return np.zeros((0, motors), dtype=np.uint8)
        sums = window_sums(ext, width)
        return np.asarray(sums[-n_pending:] >= 0.0, dtype=np.uint8)

    def whole(self, current: FloatArray, free: FloatArray, contact: FloatArray) -> UInt8Array:
        """The decision about every row of a whole input: ``process`` + ``flush``, unshifted.

        Computed in row blocks (each window's sum is the same tree of additions as in
        ``process``), so that the temporaries stay in cache.
        """
        n = current.shape[0]
        out = np.zeros(current.shape, dtype=np.uint8)
        if n == 0:
            return out
        h = self.h
        width = 2 * h + 1
        for a in range(0, n, _CORE_BLOCK_ROWS):
            b = min(n, a + _CORE_BLOCK_ROWS)
            lo, hi = max(a - h, 0), min(b + h, n)
            sl = slice(lo, hi)
            # |I_r - I_f| - |I_r - I_c|, in place
            d = np.subtract(current[sl], free[sl])
            np.abs(d, out=d)
            term = np.subtract(current[sl], contact[sl])
            d -= np.abs(term, out=term)
            parts = [d]
            if a - h < 0:
                parts.insert(0, np.repeat(d[:1], h - a, axis=0))
            if b + h > n:
                parts.append(np.repeat(d[-1:], b + h - n, axis=0))
            ext = np.concatenate(parts) if len(parts) > 1 else d
            out[a:b] = window_sums(ext, width) >= 0.0
        return out


class ThesisBackEnd:
    """Decision core plus short-contact filter, with the traces delayed alongside."""

    def __init__(
        self, method: str, settings: ThesisSettings, *, bounds: tuple[FloatArray, FloatArray]
    ) -> None:
        self.core: StaticCore | CalculatedCore
        if method == "static":
            self.core = StaticCore(*bounds)
        else:
            self.core = CalculatedCore(settings.horizon_samples)
        self.filter = ShortContactFilter(
            contact_threshold_samples=settings.contact_threshold_samples,
            verification_samples=settings.verification_samples,
        )
        self.delay_samples = self.core.delay_samples + self.filter.delay_samples
        self._traces = tuple(DelayLine(self.delay_samples) for _ in range(3))
        self._enabled = DelayLine(self.core.delay_samples)
        self._motors = 0

    def process(
        self,
        current: FloatArray,
        free: FloatArray,
        contact: FloatArray,
        enabled: BoolArray,
        *,
        lower_a: FloatArray | None = None,
        upper_a: FloatArray | None = None,
    ) -> StreamOutput:
        """Next front-end rows in, published decisions out (``lower_a``/``upper_a``: the
        Static tube per row, if it changes, e.g. online self-calibration)."""
        self._motors = current.shape[1]
        if isinstance(self.core, StaticCore):
            c = self.core.process(current, free, contact, lower_a=lower_a, upper_a=upper_a)
        else:
            c = self.core.process(current, free, contact)
        c &= self._enabled.process(enabled).astype(np.uint8)
        decided = self.filter.process(c)
        cur_d, free_d, contact_d = (
            line.process(x) for line, x in zip(self._traces, (current, free, contact), strict=True)
        )
        return StreamOutput(decided, decided.astype(np.float64), cur_d, free_d, contact_d)

    def flush(self) -> StreamOutput:
        """The held decisions at the end of the data."""
        m = self._motors
        c = self.core.flush(m)
        en = self._enabled.flush()
        if c.shape[0] and en.ndim == 2:
            c &= en[-c.shape[0] :].astype(np.uint8)
        rows = self.filter.process(c) if c.shape[0] else np.zeros((0, m), dtype=np.uint8)
        tail = self.filter.flush()
        decided = np.concatenate([rows, tail.reshape(-1, m)], axis=0)
        k = decided.shape[0]
        cur_d, free_d, contact_d = (
            line.flush().reshape(-1, m)[-k:] if k else np.zeros((0, m)) for line in self._traces
        )
        return StreamOutput(decided, decided.astype(np.float64), cur_d, free_d, contact_d)

    def whole(
        self, current: FloatArray, free: FloatArray, contact: FloatArray, enabled: BoolArray
    ) -> StreamOutput:
        """Offline: the decision about every row of a whole input, aligned with it.

        Bit for bit ``process`` then ``flush`` on a fresh back end, rows shifted back by
        ``delay_samples``, for inputs longer than ``delay_samples`` (on shorter ones the streamed
        rows misalign; these do not), without the delay lines' copies. Leaves this
        object's stream state untouched.
        """
        if isinstance(self.core, StaticCore):
            c = self.core.process(current, free, contact)
        else:
            c = self.core.whole(current, free, contact)
        en = np.asarray(enabled)
        c &= en.view(np.uint8) if en.dtype == np.bool_ else en.astype(np.uint8)  # bool: 0/1
        # the stream's filter first sees the core's delay_samples placeholder rows (0): a
        # contact at the very start is bounded by them, so the offline form feeds them too
        lead = self.core.delay_samples
        c = np.concatenate([np.zeros((lead, *c.shape[1:]), dtype=np.uint8), c])
        decided = short_contact_filter(
            c,
            contact_threshold_samples=self.filter.c,
            verification_samples=self.filter.v,
        )[lead:]
        return StreamOutput(decided, decided.astype(np.float64), current, free, contact)


_MODEL_BLOCK_ROWS = 8192  # rows per model evaluation: its temporaries stay in cache
_MIN_MODEL_ROWS = 256  # fewest rows per in-place model pass of a chunk (the call overhead)
OFFLINE_MAX_THREADS = 4
"""The offline front end filters and evaluates the model in up to this many threads (no more
than the CPUs this process may use): numpy's ufuncs and scipy's FFT release the GIL, and each
thread takes its own share of the overlap-save blocks (:func:`savgol_smooth_blocks`), so the
result is bit for bit the single thread's."""
OFFLINE_THREAD_ROWS = 32768
"""Rows per thread below which the offline front end does not start another (5.5 min at 100 Hz;
each share is then several FFT groups, and a thread's start-up is small against its work)."""


def offline_threads(rows: int) -> int:
    """Threads the offline front end uses for ``rows`` rows (:data:`OFFLINE_MAX_THREADS`)."""
    try:
        cpus = len(os.sched_getaffinity(0))
    except AttributeError:  # (not on every platform)
        cpus = os.cpu_count() or 1
    return max(1, min(OFFLINE_MAX_THREADS, cpus, rows // OFFLINE_THREAD_ROWS))


class ThesisFrontEnd:
    """SG filter and model, online (streaming, centred: 25 samples late) or offline (whole).

    Online with a ``calibrator`` (:class:`~rimless.detect.adaptive.OnlineCalibrator`), the
    model's calibration comes from it sample by sample (self-calibration: ``wheels`` and
    ``angle_references_rad`` are then ignored) and a wheel's rows count as enabled only once
    it is calibrated; :attr:`last_tube` holds the Static tube of the last rows.
    """

    def __init__(
        self,
        params: Params,
        motor_ids: Sequence[str],
        wheels: Sequence[WheelCalibration],
        angle_references_rad: FloatArray,
        *,
        settings: ThesisSettings,
        variant: str,
        delta_s: float,
        calibrator: OnlineCalibrator | None = None,
    ) -> None:
        self.params = params
        self.motor_ids = tuple(motor_ids)
        self.wheels = tuple(wheels)
        self.refs = np.asarray(angle_references_rad, dtype=np.float64)
        self.variant = variant
        self.settings = settings
        self.delta_s = delta_s
        self.calibrator = calibrator
        self.delay_samples = savgol_delay_samples(settings.window, causal=False)
        self._sg: tuple[StreamingSavgol, StreamingSavgol, StreamingSavgol] | None = None
        self._pos = DelayLine(self.delay_samples)
        self._en = DelayLine(self.delay_samples)
        self.last_tube: tuple[FloatArray, FloatArray] | None = None
        """Online with a calibrator: the Static tube ``(b_l, b_u)`` of the last rows."""
        self._fused: ColumnModel | None = None

    def _filters(self) -> tuple[StreamingSavgol, StreamingSavgol, StreamingSavgol]:
        # built on first use: the offline form never needs them
        if self._sg is None:
            w, o, d = self.settings.window, self.settings.order, self.delta_s
            self._sg = (
                StreamingSavgol(window=w, order=o, delta_s=d, evaluate_at="centre"),
                StreamingSavgol(window=w, order=o, delta_s=d, evaluate_at="centre"),
                StreamingSavgol(window=w, order=o, delta_s=d, evaluate_at="centre", deriv=1),
            )
        return self._sg

    def _column_model(self) -> ColumnModel | None:
        # the physical variant's in-place form, built on first use (bit for bit the same)
        if self.variant != "physical":
            return None
        if self._fused is None:
            self._fused = self._new_column_model()
        return self._fused

    def _new_column_model(self) -> ColumnModel:
        # a ColumnModel of the calibration (its work arrays are its own: one per thread)
        d = self.params.drive
        k_t, iota = d.torque_constant_nm_per_a, d.gear_ratio
        ws = self.wheels
        return ColumnModel(
            self.params,
            self.motor_ids,
            gain=np.array([x.gain for x in ws]),
            offset_a=np.array([x.offset_a for x in ws]),
            coulomb_a=np.array([x.gain * x.coulomb_friction_nm / k_t for x in ws]),
            viscous_a_s_per_rad=np.array(
                [x.gain * x.viscous_friction_nm_s_per_rad * iota / k_t for x in ws]
            ),
        )

    def model(
        self, position: FloatArray, velocity: FloatArray, acceleration: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Calibrated (I_f, I_c) per motor column (all motors at once, in row blocks).

        Bit for bit :func:`~rimless.detect.calibration.calibrated_currents_columns` at the
        angle ``position + refs``; the physical variant through :class:`ColumnModel`.
        """
        free = np.empty(velocity.shape)
        contact = np.empty(velocity.shape)
        fused = self._column_model()
        if fused is not None and velocity.ndim == 2 and velocity.shape[1] == fused.motors:
            fused.evaluate(
                position,
                velocity,
                acceleration,
                free_out=free,
                contact_out=contact,
                angle_offset_rad=self.refs,
                # a short chunk (streaming) gets work arrays a fraction of its length
                block_rows=min(fused.block_rows, max(_MIN_MODEL_ROWS, velocity.shape[0] // 4)),
            )
            return free, contact
        for a in range(0, velocity.shape[0], _MODEL_BLOCK_ROWS):
            b = a + _MODEL_BLOCK_ROWS
            free[a:b], contact[a:b] = calibrated_currents_columns(
                self.params,
                self.motor_ids,
                self.wheels,
                angle_rad=position[a:b] + self.refs,
                velocity_rad_s=velocity[a:b],
                acceleration_rad_s2=acceleration[a:b],
                variant=self.variant,
            )
        return free, contact

    def stream(self, block: StreamInput) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """Online: rows about the samples ``delay_samples`` back."""
        sg_i, sg_v, sg_a = self._filters()
        cur = sg_i.process(block.current_a)
        vel = sg_v.process(block.velocity_rad_s)
        acc = sg_a.process(block.velocity_rad_s)
        pos = self._pos.process(block.position_rad)
        en = self._en.process(block.enabled)
        if self.calibrator is None:
            free, contact = self.model(pos, vel, acc)
            return cur, free, contact, en
        rows = self.calibrator.process(cur, pos, vel, acc, en)
        self.last_tube = (rows.lower_a, rows.upper_a)
        return cur, rows.free_a, rows.contact_a, en & rows.ready

    def offline(self, block: StreamInput) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """Offline: centred filters over the whole recording (FFT, :func:`savgol_smooth_many`).

        The physical variant evaluates the model on the filtered velocity and acceleration
        block by block as :func:`savgol_smooth_blocks` yields them (never held whole); the
        values are those of :meth:`model` on the whole filtered signals. A long recording is
        filtered and modelled in :func:`offline_threads` threads, each on its own share of the
        blocks with its own model work arrays: the same values, bit for bit.
        """
        s = self.settings
        w, o, d = s.window, s.order, self.delta_s
        fused = self._column_model()
        vel_in = block.velocity_rad_s
        if fused is None or vel_in.ndim != 2 or vel_in.shape[1] != fused.motors:
            (cur,) = savgol_smooth_many(block.current_a, derivs=(0,), window=w, order=o, delta_s=d)
            vel, acc = savgol_smooth_many(vel_in, derivs=(0, 1), window=w, order=o, delta_s=d)
            free, contact = self.model(block.position_rad, vel, acc)
            return cur, free, contact, block.enabled
        cur = np.empty(block.current_a.shape)
        free = np.empty(vel_in.shape)
        contact = np.empty(vel_in.shape)
        pos = block.position_rad
        threads = offline_threads(vel_in.shape[0])
        models = [fused] + [self._new_column_model() for _ in range(threads - 1)]

        def smooth_current(part: int) -> None:
            for lo, hi, (c,) in savgol_smooth_blocks(
                block.current_a, derivs=(0,), window=w, order=o, delta_s=d, part=part, parts=threads
            ):
                cur[lo:hi] = c

        def model_part(part: int) -> None:
            for lo, hi, (v, a) in savgol_smooth_blocks(
                vel_in, derivs=(0, 1), window=w, order=o, delta_s=d, part=part, parts=threads
            ):
                models[part].evaluate(
                    pos[lo:hi],
                    v,
                    a,
                    free_out=free[lo:hi],
                    contact_out=contact[lo:hi],
                    angle_offset_rad=self.refs,
                )

        if threads == 1:
            smooth_current(0)
            model_part(0)
        else:
            with ThreadPoolExecutor(max_workers=threads) as pool:
                jobs = [pool.submit(model_part, k) for k in range(threads)]
                jobs += [pool.submit(smooth_current, k) for k in range(threads)]
                for job in jobs:
                    job.result()
        return cur, free, contact, block.enabled
