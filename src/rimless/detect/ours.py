"""Our detector: a momentum-observer residual and a two-state HMM forward filter, per wheel.

Per wheel and sample (all wheels at once, arrays of shape ``(motors,)``):

1. Residual, momentum-observer form (Haddadin, De Luca, Albu-Schaeffer, IEEE T-RO 2017): the
   external (gravity) load in current units, ``r <- r + a [(I - b) - k_J g dv/dt - r]`` with
   ``a = 1/2`` (a 20 ms observer time constant at 100 Hz), ``b`` the free-running baseline
   (offset + friction), ``k_J`` the model's inertia current per rad/s^2 and ``g`` the current
   scale, estimated as the contact amplitude over the model's peak gravity current. The
   velocity enters only through its increment ``dv`` (the momentum), never differentiated on
   its own.
2. Shape: under contact, ``r ~ N(A s(psi), sigma^2)`` with ``s = -sin(psi)/sin(pi/n)`` the
   model's normalised gravity-torque shape (the falling half scaled by eta^2: the gearbox
   passes power back at eta instead of 1/eta, ERRATA 6) and ``A > 0`` an unknown amplitude
   (scale x load); free, ``r ~ N(0, sigma^2)``. Where ``s ~ 0`` (a foot upright, where the
   thesis's I_f and I_c cross) the likelihoods coincide and the filter keeps its state.
3. HMM forward filter over {free, contact}. The transition prior depends on the wheel angle:
   the chance to switch grows with the angle turned, ``1 - exp(-lambda |dphi|)`` with half a
   switch per spoke period expected, plus a floor of 1e-3 per sample; a wheel that does not
   turn keeps its state.
4. Online adaptation, all scale-free: sigma from a running median of ``|r - E[r]|`` (MAD x
   1.4826, a multiplicative quantile tracker); ``A`` by posterior-weighted least squares with
   exponential forgetting (2 s), floored at 3 sigma so that a wheel that never touches keeps a
   clear "contact" hypothesis to reject; the baseline ``b`` as an exponential mean (1 s) of the
   current less the expected contact part; the angle reference (mod 2 pi/n) as the best of a
   grid of 24 candidate shapes by exponentially forgotten (5 s) correlation with ``r``.
5. Decision: posterior > 0.6 switches on, < 0.4 off (hysteresis).

The first ``WARMUP_SAMPLES`` samples initialise baseline and sigma (median and MAD of those
samples); meanwhile the detector publishes contact (a rover at power-up stands on its wheels).
Delay 0: the decision about sample ``k`` is published with sample ``k``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rimless._typing import FloatArray
from rimless.detect.calibration import WheelCalibration
from rimless.detect.modelterms import model_terms
from rimless.detect.stream import StreamInput, StreamOutput
from rimless.params import Params

__all__ = ["WARMUP_SAMPLES", "OursCore"]

WARMUP_SAMPLES = 10
_OBSERVER_GAIN = 0.5
_BASELINE_TIME_S = 1.0
_AMPLITUDE_TIME_S = 2.0
_ANGLE_TIME_S = 5.0
_QUANTILE_STEP = 0.03
_AMPLITUDE_FLOOR_SIGMA = 3.0
_SWITCHES_PER_SPOKE = 0.5
_HAZARD_FLOOR = 1e-3
_ON, _OFF = 0.6, 0.4
_ANGLE_GRID = 24
_LOGIT_CLIP = 30.0
_MAD_TO_SIGMA = 1.4826


class OursCore:
    """The streaming core (module docstring); ``process`` loops over samples, not motors."""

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
        self.motor_ids = tuple(motor_ids)
        m = len(self.motor_ids)
        n = params.geometry.spoke_count
        self.n = n
        self.dt = float(delta_s)
        # model constants per wheel at scale 1: inertia current per rad/s^2, peak gravity current
        k_j = np.empty(m)
        peak = np.empty(m)
        for i, mid in enumerate(self.motor_ids):
            inertia, _ = model_terms(
                params,
                mid,
                angle_rad=np.array([0.0]),
                velocity_rad_s=np.array([1.0]),
                acceleration_rad_s2=np.array([1.0]),
                variant="physical",
            )
            _, grav = model_terms(
                params,
                mid,
                angle_rad=np.array([math.pi - math.pi / n + 1e-6]),
                velocity_rad_s=np.array([1.0]),
                acceleration_rad_s2=np.array([0.0]),
                variant="physical",
            )
            k_j[i] = float(inertia[0])
            peak[i] = max(abs(float(grav[0])), 1e-12)
        self._k_j = k_j
        self._peak = peak
        self._lambda = _SWITCHES_PER_SPOKE * n / (2.0 * math.pi)
        self._grid = np.arange(_ANGLE_GRID) * (2.0 * math.pi / n / _ANGLE_GRID)
        self._sin_pin = math.sin(math.pi / n)
        self._eta2 = params.drive.gearbox_efficiency**2
        self._a_b = self.dt / _BASELINE_TIME_S
        self._a_a = self.dt / _AMPLITUDE_TIME_S
        self._a_d = self.dt / _ANGLE_TIME_S
        # state
        self._seen = 0
        self._warm_i: list[FloatArray] = []
        self.b = np.zeros(m)
        self.r = np.zeros(m)
        self.q = np.ones(m)
        self.logit = np.zeros(m)
        self.decision = np.ones(m, dtype=np.uint8)
        self.num_a = np.zeros(m)
        self.den_a = np.zeros(m)
        self.amp = np.zeros(m)
        self.s_rs = np.zeros((m, _ANGLE_GRID))
        self.s_ss = np.full((m, _ANGLE_GRID), 1e-12)
        self.delta = np.zeros(m)
        self._known_ref = np.zeros(m, dtype=bool)
        self._init_amp = np.full(m, np.nan)
        if angle_references_rad is not None:
            for i, ref in enumerate(angle_references_rad):
                if ref is not None:
                    self.delta[i] = float(ref)
                    self._known_ref[i] = True
        if wheels is not None:
            self._init_amp = np.array([w.gain for w in wheels]) * peak
        self.v_prev = np.zeros(m)
        self.pos_prev = np.zeros(m)

    def _start(self, block: StreamInput) -> None:
        cur = np.asarray(self._warm_i)
        med = np.median(cur, axis=0)
        mad = np.median(np.abs(cur - med), axis=0)
        spread = np.maximum(mad * _MAD_TO_SIGMA, 1e-9 * (np.abs(med) + 1e-9))
        self.b = med
        self.q = spread / _MAD_TO_SIGMA
        amp0 = np.where(np.isfinite(self._init_amp), self._init_amp, 0.0)
        self.amp = np.maximum(amp0, _AMPLITUDE_FLOOR_SIGMA * spread)
        del block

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
        n = self.n
        period = 2.0 * math.pi / n
        for k in range(rows):
            cur = cur_all[k]
            pos = pos_all[k]
            vel = vel_all[k]
            if self._seen < WARMUP_SAMPLES:
                self._warm_i.append(cur.copy())
                self._seen += 1
                self.v_prev = vel.copy()
                self.pos_prev = pos.copy()
                if self._seen == WARMUP_SAMPLES:
                    self._start(block)
                contact[k] = en_all[k].astype(np.uint8)
                prob[k] = 0.5
                filt[k] = cur
                free[k] = cur
                cont[k] = cur
                continue
            en = en_all[k]
            self._seen += 1
            psi = np.mod(pos + self.delta - math.pi + math.pi / n, period) - math.pi / n
            s = -np.sin(psi) / self._sin_pin
            # the gearbox passes the load back at eta, not 1/eta (ERRATA 6): shape of I_c - I_f
            s = np.where(s * vel >= 0.0, s, self._eta2 * s)
            gain = self.amp / self._peak
            inertial = self._k_j * gain * (vel - self.v_prev) / self.dt
            r = self.r + _OBSERVER_GAIN * ((cur - self.b) - inertial - self.r)
            sigma = _MAD_TO_SIGMA * self.q
            # predict (angle-dependent hazard), then update
            hazard = 1.0 - np.exp(-self._lambda * np.abs(pos - self.pos_prev)) + _HAZARD_FLOOR
            p = 1.0 / (1.0 + np.exp(-self.logit))
            p_pred = p * (1.0 - hazard) + (1.0 - p) * hazard
            a_s = self.amp * s
            llr = a_s * (2.0 * r - a_s) / (2.0 * sigma * sigma)
            logit = np.log(p_pred) - np.log1p(-p_pred) + llr
            logit = np.clip(logit, -_LOGIT_CLIP, _LOGIT_CLIP)
            p = 1.0 / (1.0 + np.exp(-logit))
            # adapt (only where the drive is enabled)
            e = r - p * a_s
            q = self.q * (1.0 + _QUANTILE_STEP * np.where(np.abs(e) > self.q, 1.0, -1.0))
            b = self.b + self._a_b * ((cur - inertial - p * a_s) - self.b)
            num = self.num_a + self._a_a * (p * r * s - self.num_a)
            den = self.den_a + self._a_a * (p * s * s - self.den_a)
            amp_ls = np.where(den > 1e-6, num / np.maximum(den, 1e-12), self.amp)
            amp = np.maximum(amp_ls, _AMPLITUDE_FLOOR_SIGMA * _MAD_TO_SIGMA * q)
            sg = -np.sin(
                np.mod(pos[:, None] + self._grid[None, :] - math.pi + math.pi / n, period)
                - math.pi / n
            )
            s_rs = self.s_rs + self._a_d * (r[:, None] * sg - self.s_rs)
            s_ss = self.s_ss + self._a_d * (sg * sg - self.s_ss)
            best = np.argmax(s_rs / np.sqrt(s_ss), axis=1)
            delta = np.where(self._known_ref, self.delta, self._grid[best])
            dec = np.where(p > _ON, 1, np.where(p < _OFF, 0, self.decision)).astype(np.uint8)
            # commit where enabled; a disabled drive keeps its state and publishes 0
            self.r = np.where(en, r, 0.0)
            self.logit = np.where(en, logit, self.logit)
            self.q = np.where(en, q, self.q)
            self.b = np.where(en, b, self.b)
            self.num_a = np.where(en, num, self.num_a)
            self.den_a = np.where(en, den, self.den_a)
            self.amp = np.where(en, amp, self.amp)
            self.s_rs = np.where(en[:, None], s_rs, self.s_rs)
            self.s_ss = np.where(en[:, None], s_ss, self.s_ss)
            self.delta = np.where(en, delta, self.delta)
            self.decision = np.where(en, dec, self.decision).astype(np.uint8)
            self.v_prev = vel
            self.pos_prev = pos
            contact[k] = np.where(en, dec, 0)
            prob[k] = np.where(en, p, 0.0)
            filt[k] = r + self.b
            free[k] = self.b
            cont[k] = self.b + a_s
        return StreamOutput(contact, prob, filt, free, cont)

    def flush(self) -> StreamOutput:
        """Nothing is held (delay 0)."""
        m = len(self.motor_ids)
        z = np.zeros((0, m))
        return StreamOutput(z.astype(np.uint8), z, z, z, z)
