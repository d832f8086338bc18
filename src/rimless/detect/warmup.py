"""Our detector's warm-up: each wheel's start, before its air level is known.

Until a wheel has turned one spoke period with the drive enabled, the air level ``b`` of
:mod:`rimless.detect.ours` is not known. :class:`WarmUp` publishes a provisional decision
meanwhile and ends each wheel's warm-up with its air level and contact amplitude.

The provisional decision starts at contact (a rover at power-up stands on its wheels) and
follows provisional evidence: the mean of the currents over the last ``NEGATIVE_S``
(:data:`rimless.detect.machine.NEGATIVE_S`) out of a band
around the median current so far is contact; inside it for longer than the angle the contact
curve needs to cross it, back into it from below after a stretch below at least that long (a
liftoff from the stance's negative end; an inertia dip at low speed turns too little), or with
no structure at all after half a spoke period turned (a free-spinning wheel: most single samples
within the band, or the means of ``_FLAT_MEAN`` samples within ``K_SIGMA`` of their own noise
around the median; a contact curve turns its gravity term through the window), air. At the end
of the warm-up ``b`` is the median over the provisional air (if a quarter of the period or
more), else over the period. That level, and the provisional decision's reference and spread,
are taken over the samples in which the wheel turned: at a standstill with the drive enabled a
free wheel's current is the sensor's offset, without the air's friction current. The warm-up
ends early, in the air, at a flat stretch: the
longest of the last ``FLAT_AIR_ANGLES`` of the period turned (a quarter down to a sixteenth,
in steps of a sixty-fourth: the stretch grows with the air phase) whose quadratic fit varies
(plus ``K_SIGMA`` standard errors) by less than ``FLAT_AIR_STRUCTURE`` of the structure seen so
far (a contact curve turns its gravity term by ~0.3 of its amplitude over that angle; the
structure is the larger of the wheel's own and the median of the other wheels', the same drive
on every wheel), at a level not above the warm-up's median by more than the band and not
significantly below zero, unless the current before it held a stance's negative end lower
than it by more than the band (:func:`after_a_liftoff`: the upward step of a liftoff;
a sensor offset below the friction current puts the air below zero, -40 mA at SCOUT's 0.1x
current scale, where a flat stretch that is the lowest current seen is still a stance's
negative end), and not while every other wheel is low too (``WARM_LOAD_SPREADS``: a synchronous
gait's common stance end, whatever the offset); ``b`` is its mean and the amplitude at least
that structure (a stance that is a
positive bump only, then the air: the running median lies between the two and the band around
it tells neither).

The warm-up is scale-free as the rest of the detector: every threshold is in units of the
current's own noise (``sigma``, the core's running median of ``|dI|``) or of the structure seen
so far. Its band constants (``k_sigma``, ``band_fraction``, ``amplitude_quantile``) are the
core's (:data:`rimless.detect.ours.K_SIGMA`, :data:`~rimless.detect.ours.BAND_FRACTION`,
:data:`~rimless.detect.ours.AMPLITUDE_QUANTILE`), given at construction.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.ndimage import median_filter

__all__ = [
    "FLAT_AIR_ANGLES",
    "FLAT_AIR_STRUCTURE",
    "FLAT_MEDIAN_SAMPLES",
    "WARM_LOAD_SPREADS",
    "WarmUp",
    "after_a_liftoff",
    "append_sample",
    "flat_fit",
]

FLAT_AIR_ANGLES = tuple(k / 64 for k in range(16, 3, -1))
"""Warm-up: a flat stretch of one of these fractions of the spoke period turned (the last
samples) is the air, the longest first: from a quarter down to a sixteenth (the shorter ones
catch the air phases of slow wheels; the sixteenth: the generalization suite's tripods at 0.25
and 0.5 rad/s 0.922 / 0.951 -> 0.933 / 0.953) in steps of a quarter of the shortest, so that
the stretch tested grows with the air phase instead of waiting for the next length to fit in
it: with only 1/4, 1/8 and 1/16 a stretch of the last quarter held the stance before the air
until a quarter period into it, the eighth being too noisy at current gain 0.1. Benchmark
driving cases (online, ``benchmarks/devloop.py``, both with the liftoff rule of
:func:`after_a_liftoff`), gain 1 / 0.1: accuracy 0.9166 / 0.8805 -> 0.9187 /
0.8817, false touchdowns per true one 0.040 / 0.043 -> 0.039 / 0.043; generalization 0.9265 ->
0.9276; probe 0.8680 -> 0.8697 (steps of an eighth of a quarter: 0.9181 / 0.8812, 0.9271,
0.8695; the ladder up to half a period instead of a quarter: 0.9167 / 0.8812)."""
FLAT_MEDIAN_SAMPLES = 3
"""The warm-up's flat-air test fits its stretch after a running median over this many samples
(``scipy.ndimage.median_filter``, the stretch is past samples, so no delay): an isolated spike
of the current sensor inside an air stretch would otherwise make the fit's residual and curve
fail the test, and the warm-up went on publishing contact in the air. A contact curve is
smooth over three samples and keeps its structure. With current spikes of 0.5 A on 0.2 % of
the samples, benchmark driving cases online at gain 1: accuracy 0.911 -> 0.916 (unperturbed
0.9158 -> 0.9164; gain 0.1 0.8655 -> 0.8652; with AR(1) noise at gain 1 0.903 -> 0.908;
generalization 0.9245 -> 0.9248; development scripts on the cached suites)."""
FLAT_AIR_STRUCTURE = 0.15
"""Flat: its fitted variation plus K_SIGMA standard errors below this fraction of the
structure seen, per quarter period of stretch (a contact curve turns by ~0.3 of its amplitude
over a quarter period)."""
WARM_LOAD_SPREADS = 0.0
"""Warm-up: a flat stretch is not the air while every other wheel's current is below its warm-up
median by more than this many of its spreads (its AMPLITUDE_QUANTILE deviation from the
median; :meth:`WarmUp._all_low`): the rover's weight is on some foot at every instant, so a
stretch that all wheels spend low together is a synchronous gait's common stance end, whatever
its level. The zero rule beside it (a level not significantly below zero) hinges on the
sensor's offset: under a common offset of +0.3 A x gain the flat negative ends of bench18 at
gain 1 (synchronous, always in contact; wheels 05 and 06, the other wheels 0.29 to 0.62 spreads
below their medians) were above zero, taken as the air, and its accuracy fell 0.999 -> 0.957;
with this test 0.999. At 0.5 they passed. 0 since 2026-12-25 (below the median at all): a
drive with more friction (``rimless.bench.robustness``'s ``friction``, 0.84 A more at gain 3)
lifts a slow synchronous gait's flat stance ends to zero as well, and there the other rear
wheel, as flat, is only 0.17-0.19 spreads below its median (gen06's rear wheels 0.656 -> 0.999
in contact); every devloop suite unperturbed, and under ``offset-0.3A``, is unchanged to the
fourth digit but spokes (two runs' false touchdowns fewer); under ``friction`` generalization
0.9072 -> 0.9195, slopes at gain 1 0.9393 -> 0.9505 (false touchdowns 0.123 -> 0.063),
benchmark at gain 1 0.9015 -> 0.9025 (``docs/detection-log.md``, 2026-12-25, 07:20-10:20 UTC).
The converse (another wheel well above its median:
the air even below zero) is no test: under -0.3 A x gain the air stretches the zero rule
rejected showed 0.07 to 0.84 spreads, stances' flat negative ends 0.72 to 1.2
(``docs/detection-log.md``, 2026-12-24, 20-22 UTC)."""
_FLAT_MEAN = 8  # warm-up flatness test: samples averaged
_FLAT_MIN = 8  # warm-up flat-air test: fewest samples in the stretch and before it
_FLAT_EVERY = 4  # the flat-air test runs on every _FLAT_EVERY-th moving warm-up sample
# the warm-up's windows are durations, so that they cover the same stretch of motion at any
# sample rate (as sample counts, 256 rows were 0.5 s at 500 Hz, a quarter of a spoke period at
# 1 rad/s: the provisional median followed a synchronous gait's contact curve and its flat
# bottom was taken as the air; simulator, rover-sync at 1 rad/s and current gain 0.1, seeds
# 1-6: the least contact fraction published per run 0.73-0.98 -> 0.88-0.99; at 100 Hz they
# are the sample counts they were)
_WARM_MAX_S = 40.96  # warm-up buffers: at most this long, s (4096 samples at 100 Hz)
_FLAT_HISTORY_S = 5.12  # warm-up flat-air test: its structure is that of this long, s
_PROVISIONAL_S = 2.56  # warm-up evidence: median over at most this long, s


class WarmUp:
    """The warm-up of every wheel of one rover (module docstring), one sample at a time.

    ``warm[i]``: wheel ``i`` is still warming up; ``z[i]``: its provisional decision (1:
    contact, the start prior), published while it is; ``active``: some wheel still is.
    :meth:`step` takes each sample after the core's noise estimate and before its state
    machine; the core's per-wheel state it reads or sets is passed to it.
    """

    def __init__(
        self,
        wheels: int,
        *,
        spoke_count: int,
        delta_s: float,
        negative_samples: int,
        k_sigma: float,
        band_fraction: float,
        amplitude_quantile: float,
    ) -> None:
        m = wheels
        self.period = 2.0 * math.pi / spoke_count
        self._sin_pin = math.sin(math.pi / spoke_count)
        self._k_sigma = k_sigma
        self._band_fraction = band_fraction
        self._quantile = amplitude_quantile
        # the windows in samples at this rate (delta_s: the sample period, s)
        dt = float(delta_s)
        self._max = max(round(_WARM_MAX_S / dt), 4 * _FLAT_MIN)
        self._flat_history = max(round(_FLAT_HISTORY_S / dt), 2 * _FLAT_MIN)
        self._neg_samples = negative_samples
        self._provisional_rows = max(round(_PROVISIONAL_S / dt), negative_samples)
        self.warm = [True] * m
        self.active = True
        self.z = [1] * m
        self.turned = [0.0] * m
        self._buf: list[np.ndarray] = []  # every row's current, the newest last
        self._z_buf: list[np.ndarray] = []  # and the provisional decisions before it
        self._moving_buf: list[np.ndarray] = []  # and whether each wheel turned in it
        self._rows = np.zeros(m, dtype=np.int64)  # rows with the drive enabled, per wheel
        self._in = [0.0] * m  # angle turned inside the provisional band
        self._last = [0.0] * m  # sign of the last provisional excursion out of the band
        self._dir = [1.0] * m  # the direction it was seen in
        self._below = [0.0] * m  # angle turned in that excursion if below
        # angle turned and direction-normalised current of each moving sample
        self._mv_angle = np.zeros((m, self._max))
        self._mv_value = np.zeros((m, self._max))
        self._mv_count = [0] * m
        self._structure = [0.0] * m

    def step(
        self,
        current: list[float],
        enabled: list[bool],
        sigma: list[float],
        dphi: list[float],
        *,
        direction: Sequence[float],
        started: Sequence[bool],
        air_level: list[float],
        amplitude: list[float],
    ) -> list[int]:
        """One sample of every wheel: its current, drive enabled, noise sigma and angle
        turned since the last sample; the core's direction of rotation and whether each
        drive has been enabled. For each wheel whose warm-up ends at this sample,
        ``air_level`` and ``amplitude`` are set in place; returns the wheels whose warm-up
        ended early, at a flat stretch (the air)."""
        m = len(self.warm)
        for i in range(m):
            self.turned[i] += dphi[i]
        self._buf.append(np.array(current))
        self._z_buf.append(np.array(self.z, dtype=np.uint8))
        self._moving_buf.append(np.array(enabled) & (np.array(dphi) > 0.0))
        if len(self._buf) > self._max:
            self._buf.pop(0)
            self._z_buf.pop(0)
            self._moving_buf.pop(0)
        warm = np.array(self.warm)
        self._rows = np.minimum(self._rows + (warm & np.array(enabled)), self._max)
        done = warm & (np.array(self.turned) >= self.period)
        if done.any():
            self._end(done, air_level, amplitude)
            for i in np.flatnonzero(done).tolist():
                self.warm[i] = False
        flat = []
        for i in range(m):
            if not self.warm[i] or not enabled[i] or dphi[i] <= 0.0:
                continue
            # (a very slow warm-up keeps the newer half)
            self._mv_count[i] = count = append_sample(
                (self._mv_angle, self._mv_value),
                i,
                self._mv_count[i],
                (self.turned[i], direction[i] * current[i]),
            )
            # (every _FLAT_EVERY moving samples, the wheels staggered)
            if count % _FLAT_EVERY == i % _FLAT_EVERY and self._flat_air(
                i, sigma[i], direction, started, air_level, amplitude
            ):
                self.warm[i] = False
                self.z[i] = 0
                flat.append(i)
        if not any(self.warm):
            self.active = False
            self._buf = []
            self._z_buf = []
            self._moving_buf = []
        else:
            self._provisional(np.array(sigma), np.array(dphi), direction)
        return flat

    def _end(self, done: np.ndarray, air_level: list[float], amplitude: list[float]) -> None:
        rows = np.asarray(self._buf)
        states = np.asarray(self._z_buf)
        moving = np.asarray(self._moving_buf)
        for i in np.flatnonzero(done).tolist():
            n_i = max(int(self._rows[i]), 1)
            # (only the rows in which the wheel turned: at a standstill a free wheel's current
            # is the sensor's offset, without the friction current of the air level)
            turned = _turned_rows(moving[-n_i:, i])
            col = rows[-n_i:, i][turned]
            air = col[states[-n_i:, i][turned] == 0]
            # the median over the provisional air if there is enough of it, else over the period
            # (a symmetric contact curve and an air phase both have their median at b)
            air_level[i] = float(np.median(air if 4 * air.size >= col.size else col))
            amplitude[i] = float(np.quantile(np.abs(col - air_level[i]), self._quantile))

    def _flat_air(
        self,
        i: int,
        sigma: float,
        direction: Sequence[float],
        started: Sequence[bool],
        air_level: list[float],
        amplitude: list[float],
    ) -> bool:
        # warm-up, wheel i: is the last stretch of FLAT_AIR_ANGLES of the spoke period turned
        # the air? In contact the gravity term turns with the angle (over a quarter period by
        # at least ~0.3 of its amplitude, n = 3 and 5, over an eighth by about half that); in
        # the air the current is flat. So: a quadratic fit over the stretch whose variation,
        # plus K_SIGMA standard errors, is below FLAT_AIR_STRUCTURE (per quarter period) of
        # the structure seen (the AMPLITUDE_QUANTILE deviation from the median), at a level not
        # significantly below zero direction-normalised current (the drive supplies the
        # friction torque in the air) unless it is where a liftoff went (after_a_liftoff), not
        # above the warm-up's median by more than the band (a flat high current is a load), and
        # not while every other wheel is low too (_all_low); the longest stretch first, the
        # shorter for slow wheels whose air phase turns less than it
        count = self._mv_count[i]
        ang = self._mv_angle[i, :count]
        vals = self._mv_value[i, :count]
        # the structure seen: over the last _FLAT_HISTORY_S of moving samples (the median and the
        # quantile by partition: np.quantile costs several times more)
        hist = vals[max(count - self._flat_history, 0) :]
        if hist.size < 2 * _FLAT_MIN:
            return False
        mid = hist.size // 2
        med = float(np.partition(hist, mid)[mid])
        dev = np.abs(hist - med)
        q = min(int(self._quantile * dev.size), dev.size - 1)
        structure = float(np.partition(dev, q)[q])
        self._structure[i] = structure
        # the other wheels' structure (their contact amplitude once warm) as well: the same
        # drive on every wheel, so a wheel whose current has stayed flat from power-up (in the
        # air before it showed any contact) is flat against the others' contact curves
        peers = [
            self._structure[j] if self.warm[j] else amplitude[j]
            for j in range(len(self.warm))
            if j != i and started[j]
        ]
        if peers:
            structure = max(structure, sorted(peers)[len(peers) // 2])
        band = self._band_fraction * structure
        starts = [
            int(np.searchsorted(ang, ang[-1] - fraction * self.period, side="left"))
            for fraction in FLAT_AIR_ANGLES
        ]
        shortest = count - starts[-1]  # samples in the shortest stretch
        for fraction, start in zip(FLAT_AIR_ANGLES, starts, strict=True):
            if start < _FLAT_MIN:  # (too little before it: no fit)
                continue
            fit = flat_fit(
                ang[start:], vals[start:], sigma, structure, fraction, k_sigma=self._k_sigma
            )
            if fit is None:
                continue
            level, se = fit
            if level > med + band:
                continue
            if level <= -2.0 * self._k_sigma * se and not after_a_liftoff(
                vals[count - hist.size : start],
                shortest,
                level - self._k_sigma * se,
                sigma,
                band,
                k_sigma=self._k_sigma,
            ):
                continue
            # nor while every other wheel is low too (_all_low: a synchronous gait's common
            # stance end, above zero too where the sensor's offset is)
            if self._all_low(i, count - start, direction, started):
                continue
            air_level[i] = direction[i] * level
            air = float(np.quantile(np.abs(hist - level), self._quantile))
            amplitude[i] = max(air, structure)
            return True
        return False

    def _all_low(
        self, i: int, rows: int, direction: Sequence[float], started: Sequence[bool]
    ) -> bool:
        # warm-up, wheel i, its last `rows` samples: is every other wheel's direction-normalised
        # current meanwhile below its median (over the last _FLAT_HISTORY_S of rows) by more
        # than WARM_LOAD_SPREADS of its spread (its AMPLITUDE_QUANTILE deviation from that
        # median)? The rover's weight is on some foot at every instant, so a stretch that every
        # wheel spends low is the negative end of a synchronous gait's stances, not the air,
        # whatever the current's offset (as _load_share does with the templates). False
        # without two other wheels that have turned, or if the stretch is more than half the
        # history
        x = np.asarray(self._buf[-self._flat_history :]) * np.asarray(direction)
        if rows < _FLAT_MIN or rows > x.shape[0] // 2:
            return False
        med = np.median(x, axis=0)
        spread = np.quantile(np.abs(x - med), self._quantile, axis=0)
        recent = x[-rows:].mean(axis=0)
        others = [
            float((recent[j] - med[j]) / spread[j])
            for j in range(x.shape[1])
            if j != i and started[j] and self.turned[j] > 0.0 and spread[j] > 0.0
        ]
        return len(others) >= 2 and max(others) < -WARM_LOAD_SPREADS

    def _provisional(self, sigma: np.ndarray, dphi: np.ndarray, direction: Sequence[float]) -> None:
        # warm-up evidence, starting from contact (a rover at power-up stands on its wheels):
        # the mean of the currents over the last NEGATIVE_S out of a band around the median
        # current so far is contact; inside it for longer than the angle the contact curve
        # needs to cross it, back in it from below (a liftoff), or with no structure at all (a
        # free wheel), air
        # (only rows with the drives enabled: a disabled drive's current says nothing about the
        # air level; the window is the shortest enabled history among the warming wheels)
        counts = [int(c) for c, w in zip(self._rows.tolist(), self.warm, strict=True) if w]
        window = min([c for c in counts if c > 0], default=1)
        buf = self._buf
        rows = np.asarray(buf[-min(window, self._provisional_rows) :])
        # the reference and the spread over the whole window, every stride-th row (no more rows
        # than _PROVISIONAL_S holds, the newest included): the warm-up's own period turned, not
        # the last seconds (at a slow wheel those are a fraction of a period and the median
        # follows the contact curve; rover-sync at 0.1 and 0.25 rad/s, current gain 0.1, seeds
        # 11-12: 0.858 / 0.870 and 0.932 / 0.973 -> 0.955 / 0.888 and 0.995 / 0.974)
        n = min(window, len(buf))
        stride = -(-n // self._provisional_rows)
        first = len(buf) - n + (n - 1) % stride
        sparse = np.asarray(buf[first::stride])
        # (over the rows in which each wheel turned: at a standstill a free wheel's current is
        # the sensor's offset, without the air's friction current)
        ref, spread = _moving_stats(
            sparse, np.asarray(self._moving_buf[first::stride]), self._quantile
        )
        d = np.asarray(direction)
        k = min(self._neg_samples, rows.shape[0])
        y = d * (rows[-k:].mean(axis=0) - ref)
        th = np.maximum(self._k_sigma * sigma / math.sqrt(k), self._band_fraction * spread)
        zone = np.where(y > th, 1.0, np.where(y < -th, -1.0, 0.0))
        out = zone != 0.0
        # (a reversal starts afresh: the sign of an excursion is relative to the direction)
        last = np.where(d == np.asarray(self._dir), np.asarray(self._last), 0.0)
        self._dir = d.tolist()
        slope = np.maximum(spread, 1e-300) / self._sin_pin
        timeout = 2.0 * th / slope
        # back into the band from below after a stance's negative end (below for at least the
        # angle the contact curve needs to cross the band: not an inertia dip at low speed)
        below = np.where(zone < 0.0, np.asarray(self._below) + dphi, 0.0)
        below = np.where(out, below, np.asarray(self._below))
        lift = ~out & (last < 0.0) & (y > -0.5 * th) & (below >= timeout)
        self._below = np.where(lift, 0.0, below).tolist()
        self._last = np.where(out, zone, np.where(lift, 0.0, last)).tolist()
        warm_in = np.where(out, 0.0, np.asarray(self._in) + dphi)
        self._in = warm_in.tolist()
        # no structure at all after half a period (at current gain 0.1 a contact curve needs
        # that long to show above the noise; a quarter called most stances air): most
        # deviations inside the band, or the
        # mean of _FLAT_MEAN samples within K_SIGMA of its own noise (a contact curve turns
        # its gravity term through the window; a free wheel only shows noise)
        ell = min(_FLAT_MEAN, rows.shape[0])
        csum = np.cumsum(rows, axis=0)
        smooth = (csum[ell - 1 :] - np.vstack([np.zeros((1, rows.shape[1])), csum[:-ell]])) / ell
        turning = np.asarray(self._moving_buf[-rows.shape[0] :])[ell - 1 :]
        smooth_spread = _moving_stats(smooth - ref, turning, self._quantile, absolute=True)[1]
        flat = ((spread <= th) | (smooth_spread <= self._k_sigma * sigma / math.sqrt(ell))) & (
            np.asarray(self.turned) >= 0.5 * self.period
        )
        z = np.where(out, 1, np.where((warm_in > timeout) | flat | lift, 0, np.asarray(self.z)))
        self.z = [int(v) for v in z.tolist()]


def append_sample(
    series: Sequence[np.ndarray], i: int, count: int, values: Sequence[float | bool]
) -> int:
    """One sample appended to row ``i`` of each array of ``series`` (shape ``(wheels,
    capacity)``, the row holding ``count`` samples), one value per array; a full row first keeps
    its newer half. Returns the row's new count."""
    capacity = series[0].shape[1]
    if count == capacity:
        half = capacity // 2
        for array in series:
            array[i, :half] = array[i, half:]
        count = half
    for array, value in zip(series, values, strict=True):
        array[i, count] = value
    return count + 1


def _turned_rows(moving: np.ndarray) -> np.ndarray:
    # per column of `moving` (rows, or rows x wheels): the rows in which the wheel turned, or
    # every row if it turned in none of them
    keep: np.ndarray = moving | ~moving.any(axis=0)
    return keep


def _moving_stats(
    values: np.ndarray, moving: np.ndarray, quantile: float, *, absolute: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    # per column of `values` (rows, wheels): the median and the `quantile` of the absolute
    # deviations from it (from 0 if `absolute`), over the rows in which that wheel turned
    # (`moving`), or over every row if it turned in none of them
    if moving.all():
        ref = np.zeros(values.shape[1]) if absolute else np.median(values, axis=0)
        return ref, np.quantile(np.abs(values - ref), quantile, axis=0)
    masked = np.where(_turned_rows(moving), values, np.nan)
    ref = np.zeros(values.shape[1]) if absolute else np.nanmedian(masked, axis=0)
    return ref, np.nanquantile(np.abs(masked - ref), quantile, axis=0)


def after_a_liftoff(
    before: np.ndarray, ell: int, floor: float, sigma: float, band: float, *, k_sigma: float
) -> bool:
    """Whether a flat stretch significantly below zero, at least at ``floor``, is where a
    liftoff from a stance's negative end went: since the current ``before`` it was last above
    ``floor`` by more than ``band`` (a contact curve's positive part, the start-up's
    transient), a mean of ``ell`` samples (the shortest flat stretch's) was below ``floor`` by
    more than the band and ``k_sigma`` of its noise (``sigma`` per sample): the upward step out
    of a stance into the air, whatever the air's sign (a sensor offset below the friction
    current)."""
    ell = max(ell, _FLAT_MIN)
    before = median_filter(before, size=FLAT_MEDIAN_SAMPLES, mode="nearest")
    high = np.flatnonzero(before > floor + band)
    if high.size:
        before = before[high[-1] + 1 :]
    if before.size < ell:
        return False
    csum = np.concatenate(([0.0], np.cumsum(before)))
    low = float(((csum[ell:] - csum[:-ell]) / ell).min())
    return low + k_sigma * sigma / math.sqrt(ell) + band < floor


def flat_fit(
    ang: np.ndarray,
    win: np.ndarray,
    sigma: float,
    structure: float,
    fraction: float,
    *,
    k_sigma: float,
) -> tuple[float, float] | None:
    """The mean of a flat stretch of the current ``win`` at the angles turned ``ang`` and its
    standard error; None if it is not flat or too short. Flat: the range of its quadratic fit
    plus ``k_sigma`` standard errors (``sigma``: the noise per sample) is under
    :data:`FLAT_AIR_STRUCTURE` of ``structure`` per quarter period the stretch spans
    (``fraction`` of the spoke period)."""
    nwin = win.size
    if nwin < _FLAT_MIN:
        return None
    allowed = FLAT_AIR_STRUCTURE * (4.0 * fraction) * structure
    # (the cheap test first: no fit can pass if its noise alone fills the allowance)
    if k_sigma * sigma * math.sqrt(3.0 / nwin) >= allowed:
        return None
    # (an isolated spike is not the stretch's shape)
    win = median_filter(win, size=FLAT_MEDIAN_SAMPLES, mode="nearest")
    # least squares in u (the angle scaled to [-1, 1]) by the normal equations, solved by
    # Cramer's rule (a handful of dot products: numpy's solvers cost more on 3 x 3)
    lo, hi = float(ang[0]), float(ang[-1])
    half = max(0.5 * (hi - lo), 1e-300)
    u = (ang - 0.5 * (lo + hi)) / half
    u2 = u * u
    s1, s2, s3, s4 = float(u.sum()), float(u2.sum()), float(u2 @ u), float(u2 @ u2)
    t0, t1, t2 = float(win.sum()), float(u @ win), float(u2 @ win)
    s0 = float(nwin)
    det = s0 * (s2 * s4 - s3 * s3) - s1 * (s1 * s4 - s2 * s3) + s2 * (s1 * s3 - s2 * s2)
    if abs(det) <= 1e-12 * s0 * s4 * s4:
        return None
    c0 = (t0 * (s2 * s4 - s3 * s3) - s1 * (t1 * s4 - s3 * t2) + s2 * (t1 * s3 - s2 * t2)) / det
    c1 = (s0 * (t1 * s4 - s3 * t2) - t0 * (s1 * s4 - s2 * s3) + s2 * (s1 * t2 - t1 * s2)) / det
    c2 = (s0 * (s2 * t2 - t1 * s3) - s1 * (s1 * t2 - t1 * s2) + t0 * (s1 * s3 - s2 * s2)) / det
    ss_res = float(win @ win) - (c0 * t0 + c1 * t1 + c2 * t2)
    s_res = math.sqrt(max(ss_res / (nwin - 3), sigma * sigma))
    se = s_res * math.sqrt(3.0 / nwin)  # mean standard error of a quadratic fit
    # the fitted curve's range over the stretch: its ends, and its vertex if inside
    ends = [c0 + c1 * v + c2 * v * v for v in (float(u[0]), float(u[-1]))]
    if c2 != 0.0 and abs(c1 / (2.0 * c2)) < 1.0:
        ends.append(c0 - c1 * c1 / (4.0 * c2))
    level = t0 / s0
    if max(ends) - min(ends) + k_sigma * se >= allowed:
        return None
    return level, se
