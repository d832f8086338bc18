"""Our detector: the gravity residual's level and the direction of its steps, per wheel.

Physics (docs/detection.md): in the air the current is a constant ``b`` (offset plus friction)
plus noise; a standing spoke adds the gravity torque ``~ A s(psi)``, ``s = -sin(psi)/sin(pi/n)``
(eq. 3.28-3.31), which is positive after a touchdown (the foot lifts the body), falls smoothly
through 0 with the foot upright and is negative before liftoff (the body falls forward). So a
touchdown is an upward step of the direction-normalised residual ``y = sgn(w) (I - b)`` to a
positive level; a liftoff is an upward step from a negative level back to ~0; the spoke
transfer of a synchronous gait is an upward step from negative to positive; and the only place
where a wheel in contact has ``y ~ 0`` is the downward zero crossing with the foot upright.

The streaming state machine, all wheels at once (arrays of shape ``(motors,)``):

- zones: ``y > th`` above, ``y < -th`` below, else the band;
- free -> contact when ``y`` is above (touchdown), or below for ``NEGATIVE_SAMPLES`` samples in
  a row (a load that drives the wheel, e.g. downhill or at start-up);
- contact -> free when ``y`` enters the band from below (liftoff; mid-way through a spoke
  transfer this gives the short gap the truth has there too), or stays in the band, entered from
  above, for longer than ``CROSSING_MARGIN`` times the angle the contact curve needs to cross
  it (the foot upright: the state is kept while the two hypotheses coincide);
- thresholds scale-free: ``th = max(K_SIGMA sigma_y, BAND_FRACTION A)`` with ``sigma`` the noise
  (median of ``|dI|`` times 1.4826/sqrt 2, a robust standard deviation, tracked online by a
  multiplicative quantile tracker started at the first nonzero ``|dI|``) and
  ``A`` the contact amplitude (a running ``AMPLITUDE_QUANTILE`` quantile of ``|y|`` in
  contact); ``y`` is the mean of the last ``L`` samples, ``L`` the smallest of 1..``MAX_MEAN``
  that brings ``K_SIGMA sigma / sqrt(L)`` within ``BAND_FRACTION A`` (only noisy recordings
  pay latency);
- the air level ``b`` starts as the median current over the first spoke period turned (a
  symmetric contact curve and an air phase both have their median at ``b``) and then follows
  the current in the air, with a memory of ``BASELINE_SPOKES`` spoke periods turned.

Gait-phase prior (:mod:`rimless.detect.phasemap`): on a periodic gait the contact state is a
function of the encoder angle modulo the spoke period. A per-wheel template of ``sgn(w) I`` over
that angle (exponentially forgotten per spoke period turned) is classified with the same physics
and tested against every new sample; while it predicts the current, its label at the wheel's
angle is published where it is decisive (contact bins; air bins where a standing spoke would
have shown), so transitions follow the learnt angles with no measurement latency; elsewhere, and
whenever the fit test has alarmed within the last spoke period (a lifted wheel, an obstacle,
irregular ground, a reversal), the state machine above is published. A template with no
structure beyond its own noise is a wheel in the air.

Start-up: until the wheel has turned one spoke period with the drive enabled, ``b`` is not
known; the published decision starts at contact (a rover at power-up stands on its wheels) and
follows provisional evidence: the mean of the last ``NEGATIVE_SAMPLES`` currents out of a band
around the median current so far is contact; inside it for longer than the angle the contact
curve needs to cross it, or with no structure at all (a free-spinning wheel), air. At the end
of the warm-up ``b`` is the median over the provisional air (if a quarter of the period or
more), else over the period. A wheel that does not turn keeps its state (the map is neither
tested nor learnt) unless the evidence is unambiguous (a stall or jam: the residual above the
band at zero speed is published as contact). A disabled drive is unobservable: its last decision is
kept and published. Delay 0: the decision about sample ``k`` is published with sample ``k``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rimless.detect.calibration import WheelCalibration
from rimless.detect.phasemap import PhaseMap
from rimless.detect.stream import StreamInput, StreamOutput
from rimless.params import Params

__all__ = [
    "AMPLITUDE_QUANTILE",
    "BAND_FRACTION",
    "BASELINE_SPOKES",
    "CROSSING_MARGIN",
    "DEEP_FACTOR",
    "K_SIGMA",
    "MAX_MEAN",
    "NEGATIVE_SAMPLES",
    "OursCore",
]

K_SIGMA = 3.0
"""Band half-width in noise sigmas (a Gaussian sample leaves it with probability 0.3 %)."""
BAND_FRACTION = 0.25
"""Band half-width as a fraction of the contact amplitude."""
AMPLITUDE_QUANTILE = 0.9
"""The contact amplitude A is this quantile of |y| in contact."""
MAX_MEAN = 4
"""At most this many samples are averaged (noisy recordings)."""
CROSSING_MARGIN = 3.0
"""A band entered from above is left to air after this many expected crossing angles."""
NEGATIVE_SAMPLES = 3
"""Samples in a row below the band that mean contact when coming from the air."""
BASELINE_SPOKES = 1.0
"""Memory of the air level, spoke periods turned."""
DEEP_FACTOR = 1.0
"""A liftoff from below needs the stance to have reached -DEEP_FACTOR th."""
_DIRECTION_DEADBAND_RAD_S = 0.05
_QSTEP = 0.02  # relative step of the quantile trackers (converged: +-2 % per sample)
_MAD_TO_SIGMA = 1.4826
_WARM_MAX = 4096
_PROVISIONAL_ROWS = 256  # warm-up evidence: median over at most this many recent samples


class OursCore:
    """The streaming core (module docstring)."""

    delay_samples = 0

    def __init__(
        self,
        params: Params,
        motor_ids: Sequence[str],
        *,
        delta_s: float,
        wheels: Sequence[WheelCalibration] | None = None,
        angle_references_rad: Sequence[float | None] | None = None,
        variant: str = "physical",
    ) -> None:
        del wheels, angle_references_rad, variant  # scale-free: needs none of them
        self.motor_ids = tuple(motor_ids)
        m = len(self.motor_ids)
        n = params.geometry.spoke_count
        self.n = n
        self.dt = float(delta_s)
        self.period = 2.0 * math.pi / n
        self._sin_pin = math.sin(math.pi / n)
        self.started = np.zeros(m, dtype=bool)
        self.warm = np.ones(m, dtype=bool)
        self.turned = np.zeros(m)
        self._warm_buf: list[np.ndarray] = []
        self._warm_z: list[np.ndarray] = []
        self._warm_rows = np.zeros(m, dtype=np.int64)
        self.b = np.zeros(m)
        self.q_d = np.zeros(m)  # median |dI|
        self.q_count = np.zeros(m)
        self.amp = np.zeros(m)
        self.direction = np.ones(m)
        self.z = np.ones(m, dtype=np.uint8)
        self.last_zone = np.ones(m)
        self.band_rad = np.zeros(m)
        self.neg_count = np.zeros(m)
        self.low = np.zeros(m)
        self.buf = np.zeros((MAX_MEAN, m))
        self.pos_prev = np.zeros(m)
        self.cur_prev = np.zeros(m)
        self.map = PhaseMap(m, n, crossing_margin=CROSSING_MARGIN)
        self.z_pub = np.zeros(m, dtype=np.uint8)
        self.z_warm = np.ones(m, dtype=np.uint8)
        self.warm_in = np.zeros(m)

    def _end_warmup(self, done: np.ndarray) -> None:
        rows = np.asarray(self._warm_buf)
        states = np.asarray(self._warm_z)
        for i in np.flatnonzero(done):
            n_i = max(int(self._warm_rows[i]), 1)
            col = rows[-n_i:, i]
            air = col[states[-n_i:, i] == 0]
            # the median over the provisional air if there is enough of it, else over the period
            # (a symmetric contact curve and an air phase both have their median at b)
            self.b[i] = float(np.median(air if 4 * air.size >= col.size else col))
            self.amp[i] = float(np.quantile(np.abs(col - self.b[i]), AMPLITUDE_QUANTILE))

    def _provisional(self, cur: np.ndarray, sigma: np.ndarray, dphi: np.ndarray) -> None:
        # warm-up evidence, starting from contact (a rover at power-up stands on its wheels):
        # the mean of the last NEGATIVE_SAMPLES currents out of a band around the median
        # current so far is contact; inside it for longer than the angle the contact curve
        # needs to cross it, or with no structure at all (a free wheel), air
        rows = np.asarray(self._warm_buf[-_PROVISIONAL_ROWS:])
        med = np.median(rows, axis=0)
        spread = np.quantile(np.abs(rows - med), AMPLITUDE_QUANTILE, axis=0)
        k = min(NEGATIVE_SAMPLES, rows.shape[0])
        mean = rows[-k:].mean(axis=0)
        th = np.maximum(K_SIGMA * sigma / math.sqrt(k), BAND_FRACTION * spread)
        out = np.abs(mean - med) > th
        self.warm_in = np.where(out, 0.0, self.warm_in + dphi)
        slope = np.maximum(spread, 1e-300) / self._sin_pin
        timeout = 2.0 * th / slope
        # no structure at all after a quarter period: most deviations inside the band
        flat = (spread <= th) & (self.turned >= 0.25 * self.period)
        z = np.where(out, 1, np.where((self.warm_in > timeout) | flat, 0, self.z_warm))
        self.z_warm = z.astype(np.uint8)

    def process(self, block: StreamInput) -> StreamOutput:
        """One published decision per input row."""
        rows = len(block)
        m = len(self.motor_ids)
        contact = np.empty((rows, m), dtype=np.uint8)
        prob = np.empty((rows, m))
        filt = np.empty((rows, m))
        free = np.empty((rows, m))
        cont = np.empty((rows, m))
        cur_all, pos_all, vel_all, en_all = (
            block.current_a,
            block.position_rad,
            block.velocity_rad_s,
            block.enabled,
        )
        sin_pin = self._sin_pin
        for k in range(rows):
            cur = cur_all[k]
            pos = pos_all[k]
            vel = vel_all[k]
            en = en_all[k]
            first = en & ~self.started
            self.pos_prev = np.where(first, pos, self.pos_prev)
            self.cur_prev = np.where(first, cur, self.cur_prev)
            self.started |= en
            dphi = np.where(en, np.abs(pos - self.pos_prev), 0.0)
            # noise: running median of |dI| (multiplicative quantile tracker)
            d_i = np.abs(cur - self.cur_prev)
            # (started from the first nonzero |dI|, with a step that shrinks from 1/2 to _QSTEP
            # so that it converges within tens of samples whatever the scale)
            fresh = self.q_d <= 0.0
            q0 = np.where(fresh, d_i, self.q_d)
            eta = np.maximum(_QSTEP, 1.0 / (2.0 + self.q_count))
            q_new = q0 * (1.0 + eta * np.where(d_i > q0, 1.0, -1.0))
            live = en & ~(first & fresh)
            self.q_d = np.where(live, q_new, self.q_d)
            self.q_count = self.q_count + (live & (self.q_d > 0.0))
            sigma = self.q_d * (_MAD_TO_SIGMA / math.sqrt(2.0))
            if self.warm.any():
                self.turned += dphi
                self._warm_buf.append(cur.copy())
                self._warm_z.append(self.z_warm.copy())
                if len(self._warm_buf) > _WARM_MAX:
                    self._warm_buf.pop(0)
                    self._warm_z.pop(0)
                self._warm_rows = np.minimum(self._warm_rows + (self.warm & en), _WARM_MAX)
                done = self.warm & (self.turned >= self.period)
                if done.any():
                    self._end_warmup(done)
                    self.warm &= ~done
                if not self.warm.any():
                    self._warm_buf = []
                    self._warm_z = []
                else:
                    self._provisional(cur, sigma, dphi)
            moving = np.abs(vel) > _DIRECTION_DEADBAND_RAD_S
            self.direction = np.where(moving, np.sign(vel), self.direction)
            y_raw = self.direction * (cur - self.b)
            self.buf = np.roll(self.buf, 1, axis=0)
            self.buf[0] = y_raw
            # averaging length: the least L with K sigma / sqrt(L) <= BAND_FRACTION A
            need = np.minimum((K_SIGMA * sigma) / np.maximum(BAND_FRACTION * self.amp, 1e-300), 1e3)
            ell = np.clip(np.ceil(need * need), 1, MAX_MEAN).astype(np.int64)
            csum = np.cumsum(self.buf, axis=0)
            y = csum[ell - 1, np.arange(m)] / ell
            th = np.maximum(K_SIGMA * sigma / np.sqrt(ell), BAND_FRACTION * self.amp)
            zone = np.where(y > th, 1.0, np.where(y < -th, -1.0, 0.0))
            z = self.z
            # contact -> free
            in_band = zone == 0.0
            # a liftoff comes from well below (the stance's negative end) back past -th/2
            deep = np.where(zone < 0.0, np.minimum(self.low, y), np.where(in_band, self.low, 0.0))
            from_below = (
                in_band & (self.last_zone < 0.0) & (y > -0.5 * th) & (deep < -DEEP_FACTOR * th)
            )
            band_rad = np.where(in_band, self.band_rad + dphi, 0.0)
            slope = np.maximum(np.maximum(self.amp, th), 1e-300) / sin_pin  # |dy/dpsi| near upright
            timeout = CROSSING_MARGIN * 2.0 * th / slope
            lift = (z == 1) & in_band & (from_below | (band_rad > timeout))
            # free -> contact
            neg = np.where(zone < 0.0, self.neg_count + 1.0, 0.0)
            touch = (z == 0) & ((zone > 0.0) | (neg >= NEGATIVE_SAMPLES))
            z_new = np.where(lift, 0, np.where(touch, 1, z)).astype(np.uint8)
            z_new = np.where(self.warm, self.z_warm, z_new).astype(np.uint8)
            upd = en & ~self.warm
            # adapt: air level in the air, amplitude in contact
            a_b = np.minimum(dphi / (BASELINE_SPOKES * self.period), 1.0)
            air = upd & (z_new == 0) & in_band
            self.b = np.where(air, self.b + a_b * (cur - self.b), self.b)
            ay = np.abs(y)
            step = _QSTEP * np.maximum(self.amp, th)
            amp_new = self.amp + np.where(
                ay > self.amp, step * AMPLITUDE_QUANTILE, -step * (1.0 - AMPLITUDE_QUANTILE)
            )
            self.amp = np.where(upd & (z_new == 1) & (dphi > 0.0), amp_new, self.amp)
            self.z = np.where(en, z_new, self.z).astype(np.uint8)
            self.last_zone = np.where(en & ~in_band, zone, self.last_zone)
            self.band_rad = np.where(en, band_rad, self.band_rad)
            self.neg_count = np.where(en, neg, self.neg_count)
            self.low = np.where(en & ~(in_band & ~from_below), deep, self.low)
            self.low = np.where(en & from_below, 0.0, self.low)
            self.pos_prev = np.where(en, pos, self.pos_prev)
            self.cur_prev = np.where(en, cur, self.cur_prev)
            self.map.step(
                pos,
                dphi,
                self.direction,
                self.direction * cur,
                sigma,
                self.amp,
                self.direction * self.b,
                en,
                ~self.warm,
            )
            lab, decisive = self.map.predict()
            use = self.map.reliable & decisive
            z_pub = np.where(use, lab, np.where(self.warm, self.z_warm, self.z))
            # a stalled or jammed wheel (not turning, current above the band): contact
            jam = (dphi <= 0.0) & (zone > 0.0) & ~self.warm
            z_pub = np.where(jam, 1, z_pub)
            self.z_pub = np.where(en, z_pub, self.z_pub).astype(np.uint8)
            contact[k] = self.z_pub
            prob[k] = self.z_pub
            filt[k] = self.direction * y + self.b
            free[k] = self.b
            cont[k] = self.b + self.direction * self.amp
        return StreamOutput(contact, prob, filt, free, cont)

    def flush(self) -> StreamOutput:
        """Nothing is held (delay 0)."""
        m = len(self.motor_ids)
        z = np.zeros((0, m))
        return StreamOutput(z.astype(np.uint8), z, z, z, z)
