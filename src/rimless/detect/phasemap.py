"""The gait-phase prior of ``ours``: a per-wheel template of the residual over the spoke angle.

On a periodic gait every spoke touches down and lifts off at the same encoder angle modulo the
spoke period ``2 pi / n`` whatever the current scale (the encoder is exact and its scale known;
no angle reference is needed because the map lives in encoder coordinates). So the
direction-normalised current ``x = sgn(w) I`` is, up to noise, a function of
``theta = position mod 2 pi / n``. The map holds, per wheel, ``BINS`` bins over ``theta`` and in
each an exponentially forgotten weighted mean and variance of ``x`` over the visits (a
*template*; its noise falls as ``1 / sqrt(visits)``), and it classifies the template
``REFRESH_PER_SPOKE`` times per spoke period with the same physics as the per-sample state
machine (:func:`classify_template`), relative to the air level: the air is the band around it;
a standing spoke is above or below it; a short band crossed from above to below is the foot
upright (contact). A label is *decisive* where the template could have told contact from air:
contact bins, and air bins whose band is narrow against the template's own excursion; a
template without structure beyond its noise is a wheel in the air.

Reliability is a sequential test of the template against each new sample (a one-sided CUSUM of
the normalised squared prediction error ``e^2 / s^2``, ``s^2`` the noise variance of the sample
and of the template plus the square of a band half-width): while the template predicts the
current, the map is followed (transitions at the learnt angles, no measurement latency); when a
sample run contradicts it (a wheel lifted off the ground, an unexpected obstacle, irregular
terrain, a reversal) the test alarms and the map is not used until it has again predicted the
current for ``RELEARN_SPOKES`` spoke periods turned.

Forgetting is per spoke period turned, not per second: speed does not matter, and a wheel that
does not turn changes nothing (it is neither tested nor learnt). Reversing walks the same bins,
in the other order; ``x`` changes shape, so the test alarms and the template is relearnt. Every
constant is relative to the recording's own noise, amplitude or spoke period.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "AIR_FRACTION",
    "AIR_LEVEL_BINS",
    "ALARM_LEVEL",
    "BINS",
    "CUSUM_ALLOWANCE",
    "FLAT_VISITS",
    "MAP_BAND_FRACTION",
    "MAP_K_SIGMA",
    "MAP_MEMORY_SPOKES",
    "MIN_VISITS",
    "OFFSET_SPOKES",
    "REFRESH_PER_SPOKE",
    "RELEARN_SPOKES",
    "PhaseMap",
    "classify_template",
]

BINS = 96
"""Bins per spoke period (n = 3: 1.25 deg, about one sample at 2 rad/s and 100 Hz)."""
MAP_MEMORY_SPOKES = 8.0
"""The template forgets with a time constant of this many spoke periods turned."""
MIN_VISITS = 0.75
"""A bin is known once it holds this much weight (one full visit weighs 1)."""
MAP_K_SIGMA = 4.0
"""A template bin is out of the band beyond this many of its own noise sigmas (the template is
classified ``BINS`` bins at a time, so a stricter quantile than the per-sample ``K_SIGMA``:
P(|N| > 4) = 6e-5 per bin)."""
CUSUM_ALLOWANCE = 2.0
"""Per-sample allowance of the CUSUM on ``e^2 / s^2`` (its mean is <= 1 while the map fits)."""
ALARM_LEVEL = 10.0
"""The CUSUM alarms above this (a contradiction of two band half-widths alarms in ~5 samples)."""
MAP_BAND_FRACTION = 0.1
"""Floor of the template's band half-width, a fraction of the contact amplitude (the air level
carries spoke-periodic ripple of a few per cent of it that averaging does not remove)."""
AIR_FRACTION = 0.5
"""An air bin is decisive when its band half-width is at most this fraction of the template's
largest excursion from the air level (a standing spoke there would have left the band)."""
FLAT_VISITS = 1.5
"""A template whose range is within two (median) band half-widths is a wheel in the air, decisive
after this many visits (a standing spoke always adds the gravity curve, +-A around the air)."""
AIR_LEVEL_BINS = 8
"""With at least 1/AIR_LEVEL_BINS of the bins in the air, the template's own median there is its
air level (classified again with it)."""
_SMOOTH_NOISE = math.sqrt(6.0) / 4.0  # noise factor of the [1, 2, 1] / 4 smoothing
OFFSET_SPOKES = 0.25
"""Memory (spoke periods turned) of the common offset between current and template that the
fit test tolerates (drift is slow; a lost or new gravity curve changes within the period)."""
RELEARN_SPOKES = 1.0
"""After an alarm the map is used again once it has fitted for this many spoke periods."""
REFRESH_PER_SPOKE = 4
"""The template is re-classified this many times per spoke period turned (one wheel a tick)."""


def classify_template(
    template: np.ndarray,
    threshold: np.ndarray,
    *,
    crossing_scale_bins: float,
) -> np.ndarray:
    """Contact labels (uint8) of one wheel's template, bins in the order of rotation.

    ``template[j] > threshold[j]`` is above the band, ``< -threshold[j]`` below it. Contact is
    out of the band, plus every band run no longer than ``crossing_scale_bins`` times the run's
    largest threshold (the angle the contact curve needs to cross the band) that is entered
    from above and left below (the foot upright) or entered and left on the same side (a dip
    that does not cross). Other band runs are air (a run entered from below and left above is
    a liftoff followed by a touchdown: the short gap of a synchronous gait). Out-of-band runs of
    a single bin are outliers (a stance spans many bins). The bins are circular.
    """
    zone = (template > threshold).astype(np.int64) - (template < -threshold)
    # isolated single out-of-band bins are outliers
    ext = np.concatenate((zone[-1:], zone, zone[:1]))
    lone = (zone != 0) & (ext[:-2] != zone) & (ext[2:] != zone)
    zone[lone] = 0
    b = zone.size
    out: np.ndarray = (zone != 0).astype(np.uint8)
    nz = np.flatnonzero(zone)
    if nz.size == 0 or nz.size == b:
        return out
    shift = int(nz[0])
    z = np.concatenate((zone[shift:], zone[:shift]))
    th = np.concatenate((threshold[shift:], threshold[:shift]))
    o = np.concatenate((out[shift:], out[:shift]))
    band = (z == 0).astype(np.int8)
    edges = np.diff(np.concatenate(([0], band, [0])))
    starts = np.flatnonzero(edges == 1)
    stops = np.flatnonzero(edges == -1)
    if starts.size:
        # the largest threshold of each band run [start, stop) (stop < b: zone[0] is out of it)
        bounds = np.empty(2 * starts.size, dtype=np.int64)
        bounds[0::2] = starts
        bounds[1::2] = stops
        th_max = np.maximum.reduceat(th, bounds[bounds < b])[0::2][: starts.size]
        before = z[starts - 1]
        after = z[stops % b]
        short = (stops - starts) <= crossing_scale_bins * th_max
        fill = short & (((before > 0) & (after < 0)) | (before == after))
        for a, e in zip(starts[fill], stops[fill], strict=True):
            o[a:e] = 1
    return np.concatenate((o[b - shift :], o[: b - shift]))


class PhaseMap:
    """Per-wheel templates over the spoke angle, vectorised over wheels (module docstring)."""

    def __init__(
        self, motors: int, spoke_count: int, *, crossing_margin: float, bins: int = BINS
    ) -> None:
        self.crossing_margin = crossing_margin
        self.m = motors
        self.n = spoke_count
        self.bins = bins
        self.period = 2.0 * math.pi / spoke_count
        self.bin_rad = self.period / bins
        self._decay_per_rad = 1.0 / (MAP_MEMORY_SPOKES * self.period)
        # per-bin state as nested lists: the per-sample loop reads and writes single elements
        self._mu = [[0.0] * bins for _ in range(motors)]
        self._w = [[0.0] * bins for _ in range(motors)]
        self._w2 = [[0.0] * bins for _ in range(motors)]
        self._var = [[0.0] * bins for _ in range(motors)]
        self._stamp = [[0.0] * bins for _ in range(motors)]
        self._th = [[0.0] * bins for _ in range(motors)]
        self.labels = np.zeros((motors, bins), dtype=np.uint8)
        self.decisive = np.zeros((motors, bins), dtype=bool)
        self.level = np.zeros(motors)
        self.offset = np.zeros(motors)
        self.turned = np.zeros(motors)
        self.level_ok = np.zeros(motors, dtype=bool)
        self.known = np.zeros(motors, dtype=bool)
        self.cusum = np.zeros(motors)
        self.fitted_rad = np.zeros(motors)
        self.since_refresh = np.zeros(motors)
        self.order_dir = np.ones(motors)
        self.started = np.zeros(motors, dtype=bool)
        self.bin_prev = np.zeros(motors, dtype=np.int64)
        self._rows = np.arange(motors)

    def bin_of(self, position_rad: np.ndarray) -> np.ndarray:
        """Bin index of each wheel's encoder angle."""
        frac = np.mod(position_rad, self.period) / self.period
        idx: np.ndarray = np.minimum((frac * self.bins).astype(np.int64), self.bins - 1)
        return idx

    @property
    def mean(self) -> np.ndarray:
        """The templates, shape ``(motors, bins)`` (a copy)."""
        return np.array(self._mu)

    @property
    def weight(self) -> np.ndarray:
        """The bins' weights (one full visit weighs 1) as last updated (a copy)."""
        return np.array(self._w)

    @property
    def reliable(self) -> np.ndarray:
        """Wheels whose map is known and has fitted the current for ``RELEARN_SPOKES``."""
        return self.known & (self.fitted_rad >= RELEARN_SPOKES * self.period)

    def predict(self) -> tuple[np.ndarray, np.ndarray]:
        """The map's label at each wheel's angle of the last step, and whether it is decisive."""
        j = self.bin_prev
        return self.labels[self._rows, j], self.decisive[self._rows, j]

    def step(
        self,
        position_rad: np.ndarray,
        dphi_rad: np.ndarray,
        direction: np.ndarray,
        x: np.ndarray,
        sigma: np.ndarray,
        amp: np.ndarray,
        level: np.ndarray,
        active: np.ndarray,
        ready: np.ndarray,
    ) -> None:
        """One sample: test the template against ``x``, then learn ``x`` into the bins swept.

        ``x = sgn(w) I`` is the direction-normalised current, ``level`` its air level
        ``sgn(w) b``, ``dphi_rad`` the angle turned since the previous sample (>= 0),
        ``direction`` the sign of rotation, ``sigma`` the per-sample noise, ``amp`` the contact
        amplitude, ``active`` the wheels observed and ``ready`` those whose air level and
        amplitude are known (only they are classified).
        """
        # a scalar loop over the wheels: for six motors it is several times faster than array
        # operations on arrays of six
        bins = self.bins
        period = self.period
        rate = self._decay_per_rad
        b_all = self.bin_of(position_rad).tolist()
        due_best = -1.0
        due_wheel = -1
        for i in range(self.m):
            if not active[i]:
                continue
            b_cur = int(b_all[i])
            if not self.started[i]:
                self.started[i] = True
                self.bin_prev[i] = b_cur
            d = float(dphi_rad[i])
            if d <= 0.0:  # not turning: nothing is tested, learnt or forgotten
                self.bin_prev[i] = b_cur
                continue
            xi = float(x[i])
            sig = float(sigma[i])
            turned = float(self.turned[i])
            # sequential test of the map against this sample (before it is learnt)
            f = math.exp(-(turned - self._stamp[i][b_cur]) * rate)
            w = self._w[i][b_cur] * f
            w_sq = self._w2[i][b_cur] * f * f
            var_t = w_sq / (w * w) if w > 0.0 else 1.0
            var_x = max(self._var[i][b_cur], sig * sig)
            th = max(self._th[i][b_cur], MAP_BAND_FRACTION * float(amp[i]))
            s2 = max(var_x * (1.0 + var_t) + th * th, 1e-300)
            # a slow common offset (drift of the air level) is not a contradiction of the map
            e = xi - self._mu[i][b_cur]
            off = float(self.offset[i])
            off += min(d / (OFFSET_SPOKES * period), 1.0) * (e - off)
            self.offset[i] = off
            e -= off
            fitted = float(self.fitted_rad[i]) + d
            if self.known[i]:
                cus = max(0.0, float(self.cusum[i]) + e * e / s2 - CUSUM_ALLOWANCE)
                if cus > ALARM_LEVEL:
                    cus = 0.0
                    fitted = 0.0
                self.cusum[i] = cus
            self.fitted_rad[i] = fitted
            # learn into the swept bins; forgetting per angle turned is applied lazily per bin
            turned += d
            self.turned[i] = turned
            sgn = 1 if direction[i] >= 0.0 else -1
            steps = min(((b_cur - int(self.bin_prev[i])) * sgn) % bins, bins // 2)
            if steps <= 1:
                wt = min(d / self.bin_rad, 1.0) if steps == 0 else 1.0
                self._learn(i, b_cur, wt, xi, turned)
            else:
                start = int(self.bin_prev[i])
                for k in range(1, steps + 1):
                    self._learn(i, (start + sgn * k) % bins, 1.0, xi, turned)
            self.bin_prev[i] = b_cur
            # re-classification: due every 1/REFRESH_PER_SPOKE period, at once after a reversal
            since = float(self.since_refresh[i]) + d
            self.since_refresh[i] = since
            if ready[i]:
                due = math.inf if sgn != self.order_dir[i] else since - period / REFRESH_PER_SPOKE
                if due >= 0.0 and due > due_best:
                    due_best = due
                    due_wheel = i
        if due_wheel >= 0:  # one wheel a tick
            j = due_wheel
            self.refresh(j, float(direction[j]), float(sigma[j]), float(amp[j]), float(level[j]))

    def _learn(self, i: int, j: int, wt: float, x: float, turned: float) -> None:
        # exponentially forgotten weighted mean and variance (West 1979) of bin j, forgetting
        # applied lazily: the weights decay by the angle turned since the bin was last updated
        stamp = self._stamp[i]
        f = math.exp(-(turned - stamp[j]) * self._decay_per_rad)
        stamp[j] = turned
        weight = self._w[i]
        wnew = weight[j] * f + wt
        mu = self._mu[i]
        old = mu[j]
        new = old + wt * (x - old) / wnew
        var = self._var[i]
        var[j] += wt * ((x - old) * (x - new) - var[j]) / wnew
        mu[j] = new
        weight[j] = wnew
        w2 = self._w2[i]
        w2[j] = w2[j] * f * f + wt * wt

    @staticmethod
    def _classify(t: np.ndarray, th: np.ndarray, direction: float, scale: float) -> np.ndarray:
        if direction < 0.0:
            return classify_template(t[::-1], th[::-1], crossing_scale_bins=scale)[::-1]
        return classify_template(t, th, crossing_scale_bins=scale)

    def refresh(self, i: int, direction: float, sigma: float, amp: float, level: float) -> None:
        """Classify wheel ``i``'s template (air level ``level``) in the order of rotation."""
        band = MAP_BAND_FRACTION * amp
        self.since_refresh[i] = 0.0
        self.order_dir[i] = direction
        f = np.exp(-(self.turned[i] - np.asarray(self._stamp[i])) * self._decay_per_rad)
        w = np.asarray(self._w[i]) * f
        w_sq = np.asarray(self._w2[i]) * f * f
        if np.min(w) < MIN_VISITS:
            self.known[i] = False
            self.level_ok[i] = False
            return
        spread = np.sqrt(np.maximum(np.asarray(self._var[i]), sigma * sigma))
        se = spread * np.sqrt(w_sq) / w
        # a [1, 2, 1] / 4 smoothing over neighbouring bins (circular): noise x sqrt(6) / 4
        mi = np.asarray(self._mu[i])
        ext = np.concatenate((mi[-1:], mi, mi[:1]))
        t = (ext[:-2] + 2.0 * mi + ext[2:]) / 4.0
        th = np.maximum(MAP_K_SIGMA * _SMOOTH_NOISE * se, band)
        self._th[i] = th.tolist()
        slope = max(amp, band, 1e-300) / math.sin(math.pi / self.n)
        scale = self.crossing_margin * 2.0 / slope / self.bin_rad
        # no structure beyond the template's own noise: a wheel in the air, whatever the level
        if float(np.max(t) - np.min(t)) <= 2.0 * float(np.median(th)):
            self.labels[i] = 0
            self.decisive[i] = float(np.min(w)) >= FLAT_VISITS
            self.known[i] = True
            self.level[i] = float(np.median(t))
            self.level_ok[i] = True
            return
        lab = self._classify(t - level, th, direction, scale)
        air = lab == 0
        if air.sum() < self.bins // AIR_LEVEL_BINS:
            # no air at the per-sample level: try the template's median (a symmetric contact
            # curve and an air phase both have their median at the air level)
            lab2 = self._classify(t - float(np.median(t)), th, direction, scale)
            if (lab2 == 0).sum() >= self.bins // AIR_LEVEL_BINS:
                lab = lab2
                air = lab == 0
        # the air level seen by the template itself (the per-sample one follows the decisions)
        if air.sum() >= self.bins // AIR_LEVEL_BINS:
            level = float(np.median(t[air]))
            lab = self._classify(t - level, th, direction, scale)
            self.level[i] = level
            self.level_ok[i] = True
        else:
            self.level_ok[i] = False
        t = t - level
        # an air label is decisive where a standing spoke would have shown: the band is narrow
        # against the template's own amplitude, or the template has no structure at all
        a_t = float(np.max(np.abs(t)))
        self.decisive[i] = (lab == 1) | (th <= AIR_FRACTION * a_t)
        self.labels[i] = lab
        self.known[i] = True
