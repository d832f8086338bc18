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
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from rimless._typing import BoolArray, FloatArray, UInt8Array
from rimless.detect.calibration import WheelCalibration, calibrated_currents
from rimless.detect.modelterms import model_terms
from rimless.detect.shortcontact import ShortContactFilter
from rimless.detect.stream import DelayLine, StreamInput, StreamOutput
from rimless.params import Params
from rimless.signal import StreamingSavgol, savgol_acceleration, savgol_smooth

__all__ = [
    "CalculatedCore",
    "StaticCore",
    "ThesisBackEnd",
    "ThesisFrontEnd",
    "ThesisSettings",
    "static_bounds",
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
    """

    window: int = 51
    order: int = 4
    horizon_samples: int = 10
    contact_threshold_samples: int = 10
    verification_samples: int = 10
    static_half_width: float = 0.5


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
    lo = np.empty(len(motor_ids))
    hi = np.empty(len(motor_ids))
    n = params.geometry.spoke_count
    for i, (mid, wheel) in enumerate(zip(motor_ids, wheels, strict=True)):
        v = float(typical_velocity_rad_s[i])
        v = v if abs(v) > 1e-3 else 1.0
        phi = np.array([math.pi - math.pi / n + 1e-6])  # psi just after touchdown: peak
        free, _contact = calibrated_currents(
            params,
            mid,
            wheel,
            angle_rad=phi,
            velocity_rad_s=np.array([v]),
            acceleration_rad_s2=np.array([0.0]),
            variant=variant,
        )
        _, grav = model_terms(
            params,
            mid,
            angle_rad=phi,
            velocity_rad_s=np.array([v]),
            acceleration_rad_s2=np.array([0.0]),
            variant=variant,
        )
        width = half_width * abs(float(grav[0])) * wheel.gain
        lo[i] = float(free[0]) - width
        hi[i] = float(free[0]) + width
    return lo, hi


class StaticCore:
    """Eq. 4.2: contact where the filtered current leaves the tube ``(b_l, b_u)``. Delay 0."""

    delay_samples = 0

    def __init__(self, lower_a: FloatArray, upper_a: FloatArray) -> None:
        self.lower_a = np.asarray(lower_a, dtype=np.float64)
        self.upper_a = np.asarray(upper_a, dtype=np.float64)

    def process(self, current: FloatArray, free: FloatArray, contact: FloatArray) -> UInt8Array:
        """One decision per row."""
        del free, contact
        return ((current <= self.lower_a) | (current >= self.upper_a)).astype(np.uint8)

    def flush(self, motors: int) -> UInt8Array:
        """Nothing is held."""
        return np.zeros((0, motors), dtype=np.uint8)


class CalculatedCore:
    """Eq. 3.32-3.33 over the horizon ``[t - h_t, t + h_t]``; the decision lags by ``h_t``.

    C = 1 iff ``sum |I_r - I_f| >= sum |I_r - I_c|`` over the window (the factor 1/(2 h_t) of
    both means cancels). The stream is extended by its first and last values (nearest) at
    the ends. Each window sum is taken over the same samples in the same order whatever the
    chunking, so chunked and whole input give identical decisions.
    """

    def __init__(self, horizon_samples: int) -> None:
        if horizon_samples < 0:
            raise ValueError(f"horizon_samples must be >= 0, got {horizon_samples}")
        self.h = int(horizon_samples)
        self.delay_samples = self.h
        self._hist: FloatArray | None = None

    def process(self, current: FloatArray, free: FloatArray, contact: FloatArray) -> UInt8Array:
        """Next rows in; row k decides sample k - h_t (0 before the first)."""
        d = np.abs(current - free) - np.abs(current - contact)
        m = d.shape[0]
        out = np.zeros(d.shape, dtype=np.uint8)
        if m == 0:
            return out
        if self._hist is None:
            self._hist = np.repeat(d[:1], self.h, axis=0)
        ext = np.concatenate([self._hist, d], axis=0)
        width = 2 * self.h + 1
        count = ext.shape[0] - width + 1
        if count > 0:
            sums = sliding_window_view(ext, width, axis=0).sum(axis=-1)
            out[m - count :] = sums >= 0.0
        self._hist = ext[max(ext.shape[0] - 2 * self.h, 0) :]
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
        sums = sliding_window_view(ext, width, axis=0).sum(axis=-1)
        return np.asarray(sums[-n_pending:] >= 0.0, dtype=np.uint8)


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
        self._traces = DelayLine(self.delay_samples)
        self._enabled = DelayLine(self.core.delay_samples)
        self._motors = 0

    def process(
        self, current: FloatArray, free: FloatArray, contact: FloatArray, enabled: BoolArray
    ) -> StreamOutput:
        """Next front-end rows in, published decisions out."""
        self._motors = current.shape[1]
        c = self.core.process(current, free, contact)
        c &= self._enabled.process(enabled).astype(np.uint8)
        decided = self.filter.process(c)
        tr = self._traces.process(np.stack([current, free, contact], axis=-1))
        return StreamOutput(decided, decided.astype(np.float64), tr[..., 0], tr[..., 1], tr[..., 2])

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
        tr = self._traces.flush()
        tr = tr.reshape(-1, m, 3)[-decided.shape[0] :] if decided.shape[0] else tr.reshape(0, m, 3)
        return StreamOutput(decided, decided.astype(np.float64), tr[..., 0], tr[..., 1], tr[..., 2])


class ThesisFrontEnd:
    """SG filter and model, online (streaming, centred: 25 samples late) or offline (whole)."""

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
    ) -> None:
        self.params = params
        self.motor_ids = tuple(motor_ids)
        self.wheels = tuple(wheels)
        self.refs = np.asarray(angle_references_rad, dtype=np.float64)
        self.variant = variant
        self.settings = settings
        self.delta_s = delta_s
        w, o = settings.window, settings.order
        self._sg_i = StreamingSavgol(window=w, order=o, delta_s=delta_s, evaluate_at="centre")
        self._sg_v = StreamingSavgol(window=w, order=o, delta_s=delta_s, evaluate_at="centre")
        self._sg_a = StreamingSavgol(
            window=w, order=o, delta_s=delta_s, evaluate_at="centre", deriv=1
        )
        self.delay_samples = self._sg_i.delay_samples
        self._pos = DelayLine(self.delay_samples)
        self._en = DelayLine(self.delay_samples)

    def model(
        self, position: FloatArray, velocity: FloatArray, acceleration: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        """Calibrated (I_f, I_c) per motor column."""
        free = np.empty_like(velocity)
        contact = np.empty_like(velocity)
        for j, (mid, wheel) in enumerate(zip(self.motor_ids, self.wheels, strict=True)):
            free[:, j], contact[:, j] = calibrated_currents(
                self.params,
                mid,
                wheel,
                angle_rad=position[:, j] + self.refs[j],
                velocity_rad_s=velocity[:, j],
                acceleration_rad_s2=acceleration[:, j],
                variant=self.variant,
            )
        return free, contact

    def stream(self, block: StreamInput) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """Online: rows about the samples ``delay_samples`` back."""
        cur = self._sg_i.process(block.current_a)
        vel = self._sg_v.process(block.velocity_rad_s)
        acc = self._sg_a.process(block.velocity_rad_s)
        pos = self._pos.process(block.position_rad)
        en = self._en.process(block.enabled)
        free, contact = self.model(pos, vel, acc)
        return cur, free, contact, en

    def offline(self, block: StreamInput) -> tuple[FloatArray, FloatArray, FloatArray, BoolArray]:
        """Offline: centred filters over the whole recording."""
        s = self.settings
        w, o, d = s.window, s.order, self.delta_s
        cur = savgol_smooth(block.current_a, window=w, order=o, delta_s=d)
        vel = savgol_smooth(block.velocity_rad_s, window=w, order=o, delta_s=d)
        acc = savgol_acceleration(block.velocity_rad_s, window=w, order=o, delta_s=d)
        free, contact = self.model(block.position_rad, vel, acc)
        return cur, free, contact, block.enabled
