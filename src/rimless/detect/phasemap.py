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
template without structure beyond its noise is a wheel in the air. The air level of the
template is its median over its own air bins; if the per-sample air level leaves too few of
them (it follows the decisions and may have locked off the air), the level of the template's
longest flat stretch (:func:`flat_level`), if it is longer than a contact curve can stay in a
band, else the template's median. A stance whose negative end is within the band (noise, or
the load taken over by the other wheels) is closed by a change-of-mean test after the upright
(:func:`classify_template`). :meth:`PhaseMap.low_flat_level` is the template's longest flat
stretch if it is the template's bottom and has no trend along it (the air phases of a wheel that
leaves the ground; the tail of a gravity curve's descent is a ramp): ``ours`` moves a per-sample
air level locked above the air there.

Reliability is a sequential test of the template against each new sample (a one-sided CUSUM of
the normalised squared prediction error ``e^2 / s^2``, ``s^2`` the noise variance of the sample
and of the template plus the square of a band half-width; an outlier beyond ``OUTLIER_SIGMAS``
``s`` is tested, and learnt, as that far): while the template predicts the
current, the map is followed (transitions at the learnt angles, no measurement latency); when a
sample run contradicts it (a wheel lifted off the ground, an unexpected obstacle, irregular
terrain, a reversal) the test alarms and the map is not used until it has again predicted the
current for ``RELEARN_SPOKES`` spoke periods turned.

The map is a prior for a steady gait: it is not used while the wheel turns more than
``PACE_FACTOR`` times faster or slower than the template was learnt at (braking to a stop,
speeding up), where the angles of touchdown and liftoff move.

Forgetting is per spoke period turned, not per second: speed does not matter, and a wheel that
does not turn changes nothing (it is neither tested nor learnt). Reversing walks the same bins
in the other order, and ``x`` has another shape: each wheel keeps one template per direction of
rotation; on a reversal the other one is used and its fit is tested anew. Every
constant is relative to the recording's own noise, amplitude or spoke period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TypeAlias

import numpy as np
import numpy.typing as npt
from scipy.signal import savgol_coeffs, savgol_filter

__all__ = [
    "AIR_FRACTION",
    "AIR_LEVEL_BINS",
    "ALARM_LEVEL",
    "BINS",
    "CUSUM_ALLOWANCE",
    "FLAT_FAR_SPAN",
    "FLAT_VISITS",
    "LOW_FLAT_FRACTION",
    "MAP_BAND_FRACTION",
    "MAP_K_SIGMA",
    "MAP_MEMORY_SPOKES",
    "MIN_VISITS",
    "NEGATIVE_END_DEPTH",
    "NEGATIVE_END_DESCENT",
    "OFFSET_SPOKES",
    "OUTLIER_SIGMAS",
    "PACE_FACTOR",
    "PEER_FLAT_FRACTION",
    "RAMP_DESCENT",
    "REFRESH_PER_SPOKE",
    "RELEARN_SPOKES",
    "SMOOTH_BAND_FRACTION",
    "SMOOTH_WINDOWS",
    "PhaseMap",
    "classify_template",
    "flat_level",
    "flat_level_near",
    "low_flat_level",
    "smooth_template",
]

BINS = 96
"""Bins per spoke period (n = 3: 1.25 deg, about one sample at 2 rad/s and 100 Hz)."""
MAP_MEMORY_SPOKES = 16.0
"""The template forgets with a time constant of this many spoke periods turned."""
MIN_VISITS = 0.75
"""A bin is known once it holds this much weight (one full visit weighs 1)."""
MAP_K_SIGMA = 4.0
"""A template bin is out of the band beyond this many of its own noise sigmas (the template is
classified ``BINS`` bins at a time, so a stricter quantile than the per-sample ``K_SIGMA``:
P(|N| > 4) = 6e-5 per bin)."""
CUSUM_ALLOWANCE = 2.0
"""Per-sample allowance of the CUSUM on ``e^2 / s^2`` (its mean is <= 1 while the map fits)."""
ALARM_LEVEL = 40.0
"""The CUSUM alarms above this: a contradiction of 3 noise units (``s``) alarms within 6
samples, a lifted wheel's missing stance (5 or more) within 2. Below that the map's labels are
kept: on irregular ground the current's amplitude varies from stance to stance while the
angles of touchdown and liftoff still hold (an angle-only map fitted in hindsight scores 0.90
on the benchmark suite's rough runs). Was 10: benchmark gain 1 / 0.1 accuracy 0.872 / 0.818 ->
0.874 / 0.819, false touchdowns 0.065 / 0.160 -> 0.071 / 0.146, generalization 0.906 -> 0.910
(false touchdowns 0.074 -> 0.057); 20 was in between."""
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
FLAT_FAR_SPAN = 0.5
"""A flat stretch far from the per-sample air level is the air if it spans more than this
fraction of the spoke period: the negative end of a stance (foot upright to liftoff) spans at
most ``pi / n``, half the period, and a gravity curve is not flat over all of it."""
LOW_FLAT_FRACTION = 0.25
"""A flat bottom of the template (:func:`low_flat_level`) is the air if it spans more than this
fraction of the spoke period."""
PEER_FLAT_FRACTION = 0.125
"""A stretch of the template at the other wheels' air level (:func:`flat_level_near`) is the
air if it spans more than this fraction of the spoke period (half of ``LOW_FLAT_FRACTION``: it
need not be the template's bottom, but it must be at a level known from elsewhere)."""
PACE_FACTOR = 2.0
"""The map is published only while the angle the wheel turns per sample is within this factor of
the one its template was learnt at (the mean over the template's memory, weighted by the angle
turned as the bins are): the gait-phase prior is that of a steady gait, and while the rover
brakes to a stop or speeds up the angles of touchdown and liftoff move (generalization suite,
rough ground with a stop, gen20: a stance's braking load published air at the learnt angle of
liftoff just before the stop, and a standstill keeps the state, 0.716 -> 0.864)."""
OUTLIER_SIGMAS = 5.0
"""A sample further from its bin's template than this many of the fit test's standard
deviations counts as this far, in the fit test and in what the bin learns (winsorised). An
isolated spike of the current sensor (a glitch, interference) then neither alarms the test
alone nor drags the template. A real contradiction still alarms: at most ``5^2 - 2`` = 23 per
sample against ``ALARM_LEVEL`` = 40, so a lifted wheel's missing stance (5 or more) still alarms
within 2 samples. A real change is still learnt, at first this many deviations per visit. With
current spikes of 0.5 A on 0.2 % of the samples, on the benchmark driving cases at gain 0.1:
accuracy 0.859 -> 0.864, false touchdowns 0.098 -> 0.077; unperturbed 0.8654 -> 0.8655 (gain 1
0.9163 -> 0.9158). The fit test alone clipped recovered nothing: the spikes learnt into the
templates moved the classification (development scripts, ``docs/detection.md``)."""
RELEARN_SPOKES = 1.0
"""After an alarm the map is used again once it has fitted for this many spoke periods."""
NEGATIVE_END_DESCENT = 0.25
"""A stance's negative end within the band (:func:`classify_template`) must descend along its
bins by more than this fraction of the band half-width (the means of its first and last thirds):
the body falling forward drives the wheel with a gravity torque that grows towards liftoff; a
flat stretch below the air level is the air with the level set a little too high (after the
impact peak of a fast synchronous gait the map labelled whole air phases contact)."""
NEGATIVE_END_DEPTH = 0.5
"""A stance's negative end that does not descend (:func:`classify_template`) still counts if its
mean is this many band half-widths below the air level or more and the level follows it (a
shallower dip of a smoothed template is the air's ripple or drift, as on a wheel held at a
fixed height)."""
RAMP_DESCENT = 2.0 / 3.0
"""A band run crossed from above to below, longer than a crossing, is contact if it descends by
more than this many band half-widths between its first and last thirds (a ramp: 4/3; a plateau
at the air level: 0)."""
REFRESH_PER_SPOKE = 4
"""The template is re-classified this many times per spoke period turned (one wheel a tick)."""
SMOOTH_BAND_FRACTION = 0.15
"""The template is smoothed over more bins (:func:`smooth_template`) until its noise band is at
most this fraction of its structure (the range of the template smoothed over a third of the
spoke period): a template whose noise is comparable with its contact bump (current gain 0.1, a
few visits) is otherwise split into runs of noise."""
SMOOTH_WINDOWS = (5, 9, 17, 33)
"""The Savitzky-Golay (order 2) windows tried, in bins; the last one also measures the
structure (a third of the spoke period at 96 bins)."""


def _rotation(b: int) -> tuple[np.ndarray, np.ndarray]:
    # index arrays of the circular neighbours (cached per bin count)
    got = _NEIGHBOURS.get(b)
    if got is None:
        idx = np.arange(b)
        got = ((idx - 1) % b, (idx + 1) % b)
        _NEIGHBOURS[b] = got
    return got


_NEIGHBOURS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _noise_factor(window: int) -> float:
    # the factor by which a Savitzky-Golay (order 2) smoothing over `window` bins scales white
    # noise: the root sum of squares of its coefficients
    got = _NOISE_FACTORS.get(window)
    if got is None:
        got = float(np.sqrt(np.sum(savgol_coeffs(window, 2) ** 2)))
        _NOISE_FACTORS[window] = got
    return got


_NOISE_FACTORS: dict[int, float] = {}


def smooth_template(mean: np.ndarray, se: np.ndarray) -> tuple[np.ndarray, float, int]:
    """The template smoothed over neighbouring bins (circularly), the smoothing's noise factor
    and its window, bins.

    ``[1, 2, 1] / 4`` while the noise band it leaves (``MAP_K_SIGMA`` x factor x the median
    standard error ``se``) is at most ``SMOOTH_BAND_FRACTION`` of the template's structure (the
    range of the template smoothed over the widest of ``SMOOTH_WINDOWS``); a noisier template
    gets the narrowest wider Savitzky-Golay window (order 2, ``scipy.signal.savgol_filter`` in
    ``wrap`` mode) that achieves it, at most the widest.
    """
    prev, nxt = _rotation(mean.size)
    base = (mean[prev] + 2.0 * mean + mean[nxt]) / 4.0
    windows = [w for w in SMOOTH_WINDOWS if w <= mean.size]
    if not windows:
        return base, _SMOOTH_NOISE, 3
    se_med = _median(se)
    wide = savgol_filter(mean, windows[-1], 2, mode="wrap")
    allowed = SMOOTH_BAND_FRACTION * float(wide.max() - wide.min())
    if MAP_K_SIGMA * _SMOOTH_NOISE * se_med <= allowed:
        return base, _SMOOTH_NOISE, 3
    window = next(
        (w for w in windows if MAP_K_SIGMA * _noise_factor(w) * se_med <= allowed), windows[-1]
    )
    if window == windows[-1]:
        return wide, _noise_factor(window), window
    smoothed: np.ndarray = savgol_filter(mean, window, 2, mode="wrap")
    return smoothed, _noise_factor(window), window


def classify_template(
    template: np.ndarray,
    threshold: np.ndarray,
    *,
    crossing_scale_bins: float,
    dip_scale_bins: float,
    transfer_bins: float = 0.0,
) -> np.ndarray:
    """Contact labels (uint8) of one wheel's template, bins in the order of rotation.

    ``template[j] > threshold[j]`` is above the band, ``< -threshold[j]`` below it. Contact is
    out of the band, plus every band run no longer than ``crossing_scale_bins`` times the run's
    median threshold (the angle the contact curve needs to cross the band, with a margin) that
    is entered from above and left below (the foot upright; a longer one too if it is a ramp:
    it descends by more than ``RAMP_DESCENT`` thresholds between its first and last thirds, the
    gravity curve crossing slowly because the other wheels share the load), or no longer than
    ``dip_scale_bins`` times it otherwise (no margin: a contact curve enters and leaves the band
    within the angle it needs to cross it; a longer stay is the air between a load release and
    the next touchdown, e.g. after the impact peak of a fast synchronous gait), and for a run
    entered from below and left above (a spoke transfer: the next foot lands as the last
    leaves) no longer than ``transfer_bins`` either (the width of a step in the template: the
    bins one sample sweeps plus the smoothing window; a longer run is a liftoff, the air and a
    touchdown; 0, the default, bridges none). A run entered and left above that is not short
    but falls below the air level (``template < 0``, the foot upright) is a stance whose
    negative end is within the band: contact up to the most likely change of mean back to the
    air level after the upright, if that change is significant (the mean of the bins before it
    below ``-th / sqrt(bins)``), air after it. Other band runs are air. Out-of-band runs of a
    single bin are outliers (a stance spans many bins). The bins are circular.
    """
    b = int(template.size)
    zone = (template > threshold).astype(np.int8) - (template < -threshold).astype(np.int8)
    # isolated single out-of-band bins are outliers
    prev, nxt = _rotation(b)
    lone = (zone != 0) & (zone[prev] != zone) & (zone[nxt] != zone)
    zone[lone] = 0
    out: np.ndarray = (zone != 0).astype(np.uint8)
    nz = np.flatnonzero(zone)
    if nz.size == 0 or nz.size == b:
        return out
    # band runs, circularly: scanned from the first out-of-band bin
    shift = int(nz[0])
    band = np.concatenate((zone[shift:], zone[:shift])) == 0
    edges = np.flatnonzero(np.diff(band.view(np.int8))) + 1
    if edges.size == 0:
        return out
    zl = zone.tolist()
    tl = threshold.tolist()
    cuts = edges.tolist()
    if len(cuts) % 2:
        cuts.append(b)  # the last run reaches the end of the rotated sequence
    xl = template.tolist()

    def fill(start: int, stop: int) -> None:
        # bins [start, stop) circularly, 0 <= start < 2 b
        for j in range(start, stop):
            out[j % b] = 1

    for r in range(0, len(cuts), 2):
        a = cuts[r] + shift
        e = cuts[r + 1] + shift  # the run is [a, e) circularly; bins a - 1 and e are out of it
        before = zl[(a - 1) % b]
        after = zl[e % b]
        # the run's typical band half-width (its median: the bins at a step's edge mix both
        # levels and have a large variance, so its largest is not representative)
        run_th = sorted(tl[j % b] for j in range(a, e))
        th_run = run_th[len(run_th) // 2]
        stop = -1
        if before > 0 and after > 0:
            # entered and left above: if the template falls through the air level in it (the
            # foot upright), the stance goes on while the current is below the air level (the
            # body falls forward), however shallow against the band (noise, or load taken over
            # by other wheels); its liftoff is the step back up to the air level: the most
            # likely change of mean from below the air level to it (the largest -S / sqrt(k),
            # S the sum of the first k bins after the upright), if significant (the mean of
            # those k bins below the band narrowed by averaging, th / sqrt(k)); the rest of the
            # run is air. The stretch must descend (the gravity torque of the body falling
            # forward grows towards liftoff), or be NEGATIVE_END_DEPTH band half-widths deep
            # and followed by the air level for at least as long (at gain 0.1 the descent is
            # lost in the noise, but the return to the level shows the level is right: a flat
            # stretch below a level set a little too high lasts until the next touchdown; a
            # shallower dip of a smoothed template is the air's ripple)
            up = next((j for j in range(a, e) if xl[j % b] < 0.0), -1)
            if up >= 0:
                best = th_run
                total = 0.0
                for j in range(up, e):
                    total += xl[j % b]
                    score = -total / math.sqrt(j - up + 1)
                    if score > best:
                        best = score
                        stop = j + 1
                if stop >= 0 and not (
                    _descends(xl, up, stop, NEGATIVE_END_DESCENT * th_run)
                    or (
                        -best / math.sqrt(stop - up) <= -NEGATIVE_END_DEPTH * th_run
                        and _back_at_level(xl, stop, e, min_bins=stop - up, within=0.5 * th_run)
                    )
                ):
                    stop = -1
        if stop >= 0:
            fill(a, stop)
            continue
        # a short run is contact: from above to below within the crossing angle with its
        # margin (the foot upright: the state is kept while the two hypotheses coincide); on
        # the same side within one crossing (a contact curve enters and leaves the band within
        # the angle it needs to cross it); from below to above within one crossing and within
        # the width of a step in the template (a spoke transfer: the next foot lands as the
        # last leaves; a longer stay is a liftoff, the air, a touchdown)
        down = before > 0 and after < 0
        limit = (crossing_scale_bins if down else dip_scale_bins) * th_run
        if before < 0 and after > 0:
            limit = min(limit, transfer_bins)
        short = e - a <= limit
        # a longer crossing from above to below is contact if it is a ramp (the gravity curve
        # crossing slowly: a stance whose load the other wheels share), not if it has a
        # plateau in it (a liftoff to the air, then a load driving the wheel): a ramp across
        # the band descends by 4/3 th between its first and last thirds, a plateau by ~0
        ramp = down and _descends(xl, a, e, RAMP_DESCENT * th_run)
        if short or ramp:
            fill(a, e)
    return out


def _back_at_level(
    values: list[float], start: int, stop: int, *, min_bins: int, within: float
) -> bool:
    # bins [start, stop) (circularly) are at least min_bins long and their mean is within
    # `within` of 0 (the air level)
    if stop - start < max(min_bins, 1):
        return False
    b = len(values)
    mean = sum(values[j % b] for j in range(start, stop)) / (stop - start)
    return abs(mean) <= within


def _descends(values: list[float], start: int, stop: int, by: float) -> bool:
    # the mean of the last third of bins [start, stop) (circularly) below the mean of the first
    # third by more than `by`
    b = len(values)
    k = max((stop - start) // 3, 1)
    first = sum(values[j % b] for j in range(start, start + k)) / k
    last = sum(values[j % b] for j in range(stop - k, stop)) / k
    return first - last > by


def flat_level(template: np.ndarray, threshold: np.ndarray, *, min_bins: float) -> float | None:
    """The level of the template's longest flat stretch, if it is longer than ``min_bins``.

    A candidate level is every bin's value; its stretch is the longest circular run of bins
    within ``threshold`` of it. The air is the level the current returns to between stances
    and holds for longer than a contact curve can stay in a band (which it crosses within the
    crossing angle), so the longest such run, if longer than that (``min_bins``), is the air;
    its level is the median of the template over the run. None if no run is long enough (a
    gait without air, e.g. synchronous).
    """
    return _flat_level(template, _longest_flat_run(template, threshold), min_bins=min_bins)


def _flat_level(template: np.ndarray, run: np.ndarray, *, min_bins: float) -> float | None:
    # flat_level, given the template's longest flat run (_longest_flat_run)
    return None if run.size <= min_bins else _median(template[run])


def _longest_flat_run(template: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    # the bins of the longest circular run within threshold of one bin's value (flat_level)
    b = int(template.size)
    inside = np.abs(template[None, :] - template[:, None]) <= threshold[None, :]
    twice = np.concatenate((inside, inside), axis=1)
    count = np.cumsum(twice, axis=1)
    reset = np.maximum.accumulate(np.where(twice, 0, count), axis=1)
    run = count - reset
    end = np.unravel_index(int(np.argmax(run)), run.shape)
    length = min(int(run[end]), b)
    stop = int(end[1]) + 1
    idx: np.ndarray = np.arange(stop - length, stop) % b
    return idx


def low_flat_level(
    template: np.ndarray, threshold: np.ndarray, *, min_bins: float, floor: float = 0.0
) -> float | None:
    """The level of the template's longest flat stretch if it is the air at the bottom.

    The stretch (:func:`flat_level`) must span more than ``min_bins``, lie at the template's
    minimum (within two median band half-widths of it), have no trend along it (the means of
    its first and last thirds within half a band half-width: the tail of a gravity curve's
    descent is a ramp within the band) and be above zero (the template is the
    direction-normalised current: in the air the drive supplies the friction torque,
    ``sgn(w) I > 0``; a flat stretch below zero is the load driving the wheel, a stance's
    negative end with the load shared by the other wheels), or above ``floor`` if that is
    lower (``ours`` passes the band below the other wheels' air levels: a sensor offset can put
    the air below zero). The air phases of a wheel that leaves the ground sit there; a wheel
    that never leaves it follows the gravity curve and has no long flat bottom. None otherwise.
    """
    return _low_flat_level(
        template, threshold, _longest_flat_run(template, threshold), min_bins=min_bins, floor=floor
    )


def _low_flat_level(
    template: np.ndarray, threshold: np.ndarray, run: np.ndarray, *, min_bins: float, floor: float
) -> float | None:
    # low_flat_level, given the template's longest flat run (_longest_flat_run)
    if run.size <= min_bins:
        return None
    flat = _median(template[run])
    band = _median(threshold)
    if (
        _trends(template, run, 0.5 * band)
        or flat > float(template.min()) + 2.0 * band
        or flat <= min(floor, 0.0)
    ):
        return None
    return flat


def flat_level_near(
    template: np.ndarray, threshold: np.ndarray, *, level: float, min_bins: float
) -> float | None:
    """The level of the template's longest stretch within its band of ``level``, if it is
    flat and longer than ``min_bins``.

    The stretch is the longest circular run of bins with ``|template - level| <= threshold``;
    it must span more than ``min_bins`` and have no trend along it (the means of its first and
    last thirds within half a median band half-width: a gravity curve crosses the level as a
    ramp). ``ours`` asks it for the other wheels' air level when a wheel's own has locked off
    the air and its template has no flat bottom (a wheel nearly always in contact whose short
    air phases still return to the level the other wheels' air has). None otherwise.
    """
    near = np.abs(template - level) <= threshold
    run = _longest_run(near)
    if run is None or run.size <= min_bins:
        return None
    if _trends(template, run, 0.5 * _median(threshold)):
        return None
    return _median(template[run])


def _longest_run(mask: np.ndarray) -> np.ndarray | None:
    # the bins of the longest circular run of True in mask (None if there is none, or if all
    # are True: then there is no run, the whole circle is one level)
    if not mask.any() or mask.all():
        return None
    b = int(mask.size)
    shift = int(np.flatnonzero(~mask)[0])  # a run cannot wrap over this bin
    rolled = np.concatenate((mask[shift:], mask[:shift])).view(np.int8)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], rolled, [0]))))
    starts, stops = edges[0::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    idx: np.ndarray = (np.arange(int(starts[k]), int(stops[k])) + shift) % b
    return idx


def _trends(template: np.ndarray, run: np.ndarray, by: float) -> bool:
    # the means of the first and last thirds of the run's bins differ by more than `by`
    third = max(run.size // 3, 1)
    return abs(float(template[run[:third]].mean()) - float(template[run[-third:]].mean())) > by


def _median(values: np.ndarray) -> float:
    # np.median's value, without its overhead on small arrays
    s = np.sort(values)
    h = s.size // 2
    return float(s[h]) if s.size % 2 else 0.5 * (float(s[h - 1]) + float(s[h]))


_Values: TypeAlias = Sequence[float] | npt.NDArray[np.floating]
_Flags: TypeAlias = Sequence[bool] | npt.NDArray[np.bool_]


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
        self._sin_pin = math.sin(math.pi / spoke_count)
        # per-wheel and per-bin state as (nested) lists: the per-sample loop is scalar
        self._mu = [[0.0] * bins for _ in range(2 * motors)]
        self._w = [[0.0] * bins for _ in range(2 * motors)]
        self._w2 = [[0.0] * bins for _ in range(2 * motors)]
        self._var = [[0.0] * bins for _ in range(2 * motors)]
        self._stamp = [[0.0] * bins for _ in range(2 * motors)]
        self._th = [[0.0] * bins for _ in range(2 * motors)]
        self._smoothed = [[0.0] * bins for _ in range(2 * motors)]
        self._th_fit = [[0.0] * bins for _ in range(2 * motors)]
        # the longest flat run of each slot's classified template, once asked for (None: not
        # yet; it changes only when the template is classified again)
        self._flat_runs: list[np.ndarray | None] = [None] * (2 * motors)
        # templates per wheel and direction of rotation (slot 2 i forwards, 2 i + 1 backwards)
        self._slot = [2 * i for i in range(motors)]
        self._labels = [[0] * bins for _ in range(motors)]
        self._decisive = [[False] * bins for _ in range(motors)]
        self._level = [0.0] * motors
        self._offset = [0.0] * motors
        self._turned = [0.0] * motors
        self._level_ok = [False] * motors
        self._known = [False] * motors
        self._cusum = [0.0] * motors
        self._fitted = [0.0] * motors
        self._since = [0.0] * motors
        self._order_dir = [1.0] * motors
        self._started = [False] * motors
        self._bin_prev = [0] * motors
        self._sweep = [0.0] * motors  # bins swept per sample, forgotten per spoke period turned
        # the angle per sample the template was learnt at (per slot, its memory) and the last
        self._pace = [0.0] * (2 * motors)
        self._pace_w = [0.0] * (2 * motors)
        self._step_rad = [0.0] * motors
        # whether the other wheels carry the load while wheel i's current is at its lowest
        # (set by the caller, rimless.detect.ours): its flat bottom may then be the air below
        # zero (low_flat_level's floor)
        self.load_elsewhere = [False] * motors
        # each template's largest excursion from its air level, as last classified
        self.peak = [0.0] * motors
        # the last tested sample's squared error against the template (no offset removed), in
        # units of the fit test's variance
        self._error_z2 = [math.inf] * motors

    def bin_of(self, position_rad: np.ndarray) -> np.ndarray:
        """Bin index of each wheel's encoder angle."""
        frac = np.mod(position_rad, self.period) / self.period
        idx: np.ndarray = np.minimum((frac * self.bins).astype(np.int64), self.bins - 1)
        return idx

    @property
    def mean(self) -> np.ndarray:
        """The templates, shape ``(motors, bins)`` (a copy)."""
        return np.array([self._mu[j] for j in self._slot])

    @property
    def weight(self) -> np.ndarray:
        """The bins' weights (one full visit weighs 1) as last updated (a copy)."""
        return np.array([self._w[j] for j in self._slot])

    @property
    def labels(self) -> np.ndarray:
        """The templates' contact labels, shape ``(motors, bins)`` (a copy)."""
        return np.array(self._labels, dtype=np.uint8)

    @property
    def decisive(self) -> np.ndarray:
        """Where the labels are decisive, shape ``(motors, bins)`` (a copy)."""
        return np.array(self._decisive, dtype=bool)

    @property
    def level(self) -> np.ndarray:
        """Each template's air level (direction-normalised current)."""
        return np.array(self._level)

    @property
    def known(self) -> np.ndarray:
        """Wheels whose every bin has been visited enough to be classified."""
        return np.array(self._known, dtype=bool)

    @property
    def reliable(self) -> np.ndarray:
        """Wheels whose map is known and has fitted the current for ``RELEARN_SPOKES``."""
        return np.array([self._reliable(i) for i in range(self.m)], dtype=bool)

    def _reliable(self, i: int) -> bool:
        return self._known[i] and self._fitted[i] >= RELEARN_SPOKES * self.period

    def _classified(self, i: int) -> tuple[np.ndarray, np.ndarray] | None:
        # wheel i's smoothed template and its band half-widths as last classified; None while
        # it is not known
        if not self._known[i]:
            return None
        slot = self._slot[i]
        return np.array(self._smoothed[slot]), np.array(self._th[slot])

    def low_flat_level(
        self, i: int, *, min_fraction: float = LOW_FLAT_FRACTION, floor: float = 0.0
    ) -> float | None:
        """:func:`low_flat_level` of wheel ``i``'s template; None while it is not known."""
        got = self._classified(i)
        if got is None:
            return None
        t, th = got
        run = self._flat_run(self._slot[i], t, th)
        return _low_flat_level(t, th, run, min_bins=min_fraction * self.bins, floor=floor)

    def _flat_run(self, slot: int, t: np.ndarray, th: np.ndarray) -> np.ndarray:
        # the longest flat run of slot's classified template t (band th), computed once per
        # classification
        run = self._flat_runs[slot]
        if run is None:
            run = _longest_flat_run(t, th)
            self._flat_runs[slot] = run
        return run

    def shape(self, i: int) -> tuple[float, float, float] | None:
        """Wheel ``i``'s template as classified: its lower quartile, its median and its
        spread (the 0.9 quantile of its distance from the median); None while it is not
        known."""
        got = self._classified(i)
        if got is None:
            return None
        t = got[0]
        low, mid = (float(v) for v in np.quantile(t, [0.25, 0.5]))
        return low, mid, float(np.quantile(np.abs(t - mid), 0.9))

    def flat_level_near(
        self, i: int, *, level: float, min_fraction: float = PEER_FLAT_FRACTION
    ) -> float | None:
        """:func:`flat_level_near` of wheel ``i``'s template; None while it is not known."""
        got = self._classified(i)
        if got is None:
            return None
        return flat_level_near(*got, level=level, min_bins=min_fraction * self.bins)

    def predict(self) -> tuple[np.ndarray, np.ndarray]:
        """The map's label at each wheel's angle of the last step, and whether it is decisive."""
        j = self._bin_prev
        lab = [self._labels[i][j[i]] for i in range(self.m)]
        dec = [self._decisive[i][j[i]] for i in range(self.m)]
        return np.array(lab, dtype=np.uint8), np.array(dec, dtype=bool)

    def usable(self, i: int) -> bool:
        """Whether wheel ``i``'s map is reliable and decisive at its angle of the last step."""
        return (
            self._decisive[i][self._bin_prev[i]]
            and self._reliable(i)
            and self._pace[self._slot[i]] <= PACE_FACTOR * self._step_rad[i]
            and self._step_rad[i] <= PACE_FACTOR * self._pace[self._slot[i]]
        )

    def says_contact(self, i: int, *, k_sigma: float) -> bool:
        """Whether wheel ``i``'s template, once known, labels its angle of the last step contact
        (always decisive) and predicted the last sample tested within ``k_sigma`` of the fit
        test's standard deviation (the template itself, no drift of the air level taken off:
        a lifted wheel's current at the air level contradicts the stances its template holds),
        whether or not the fit test lets the map be published."""
        return (
            self._known[i]
            and self._labels[i][self._bin_prev[i]] == 1
            and self._error_z2[i] <= k_sigma * k_sigma
        )

    def says_air(self, i: int) -> bool:
        """Whether wheel ``i``'s template, once known, labels its angle of the last step air,
        decisively, whether or not the fit test lets the map be published."""
        j = self._bin_prev[i]
        return self._known[i] and self._labels[i][j] == 0 and self._decisive[i][j]

    def label(self, i: int) -> int:
        """The map's label of wheel ``i`` at its angle of the last step."""
        return self._labels[i][self._bin_prev[i]]

    def expected(self, i: int) -> tuple[float, float]:
        """Wheel ``i``'s (smoothed) template at its angle of the last step, and its air level.

        Direction-normalised current, the template of the current direction of rotation.
        """
        return self._smoothed[self._slot[i]][self._bin_prev[i]], self._level[i]

    def step(
        self,
        position_rad: _Values,
        dphi_rad: _Values,
        direction: _Values,
        x: _Values,
        sigma: _Values,
        amp: _Values,
        level: _Values,
        active: _Flags,
        ready: _Flags,
    ) -> None:
        """One sample: test the template against ``x``, then learn ``x`` into the bins swept.

        ``x = sgn(w) I`` is the direction-normalised current, ``level`` its air level
        ``sgn(w) b``, ``dphi_rad`` the angle turned since the previous sample (>= 0),
        ``direction`` the sign of rotation, ``sigma`` the per-sample noise, ``amp`` the contact
        amplitude, ``active`` the wheels observed and ``ready`` those whose air level and
        amplitude are known (only they are classified). Sequences of one value per wheel.
        """
        # a scalar loop over the wheels: for six motors it is several times faster than array
        # operations on arrays of six
        bins = self.bins
        period = self.period
        rate = self._decay_per_rad
        due_best = -1.0
        due_wheel = -1
        for i in range(self.m):
            if not active[i]:
                continue
            p = float(position_rad[i])
            b_cur = min(int((p % period) / period * bins), bins - 1)
            if not self._started[i]:
                self._started[i] = True
                self._bin_prev[i] = b_cur
            d = float(dphi_rad[i])
            self._step_rad[i] = max(d, 0.0)
            if d <= 0.0:  # not turning: nothing is tested, learnt or forgotten
                self._bin_prev[i] = b_cur
                continue
            xi = float(x[i])
            sig = float(sigma[i])
            turned = self._turned[i]
            sgn = 1 if direction[i] >= 0.0 else -1
            slot = 2 * i + (sgn < 0)
            if slot != self._slot[i]:
                # a reversal: x = sgn(w) I has another shape, so the other direction's template
                # is used, and its fit is tested anew
                self._slot[i] = slot
                self._cusum[i] = 0.0
                self._fitted[i] = 0.0
                self._offset[i] = 0.0
                self._known[i] = False
            # sequential test of the map against this sample (before it is learnt)
            f = math.exp(-(turned - self._stamp[slot][b_cur]) * rate)
            w = self._w[slot][b_cur] * f
            w_sq = self._w2[slot][b_cur] * f * f
            var_t = w_sq / (w * w) if w > 0.0 else 1.0
            var_x = max(self._var[slot][b_cur], sig * sig)
            th = max(self._th_fit[slot][b_cur], MAP_BAND_FRACTION * float(amp[i]))
            s2 = max(var_x * (1.0 + var_t) + th * th, 1e-300)
            # a slow common offset (drift of the air level) is not a contradiction of the map
            mu_b = self._mu[slot][b_cur]
            e = xi - mu_b
            self._error_z2[i] = e * e / s2  # (without that offset: says_contact)
            # an outlier counts as OUTLIER_SIGMAS deviations, in the test and in what is learnt
            limit = OUTLIER_SIGMAS * math.sqrt(s2)
            e = min(max(e, -limit), limit)
            x_learn = min(max(xi, mu_b - limit), mu_b + limit) if w >= MIN_VISITS else xi
            off = self._offset[i]
            off += min(d / (OFFSET_SPOKES * period), 1.0) * (e - off)
            self._offset[i] = off
            e -= off
            fitted = self._fitted[i] + d
            if self._known[i]:
                cus = max(0.0, self._cusum[i] + e * e / s2 - CUSUM_ALLOWANCE)
                if cus > ALARM_LEVEL:
                    cus = 0.0
                    fitted = 0.0
                self._cusum[i] = cus
            self._fitted[i] = fitted
            # learn into the swept bins; forgetting per angle turned is applied lazily per bin
            turned += d
            self._turned[i] = turned
            steps = min(((b_cur - self._bin_prev[i]) * sgn) % bins, bins // 2)
            if steps <= 1:
                wt = min(d / self.bin_rad, 1.0) if steps == 0 else 1.0
                self._learn(slot, b_cur, wt, x_learn, turned)
            else:
                start = self._bin_prev[i]
                for k in range(1, steps + 1):
                    self._learn(slot, (start + sgn * k) % bins, 1.0, x_learn, turned)
            self._bin_prev[i] = b_cur
            self._sweep[i] += min(d / period, 1.0) * (d / self.bin_rad - self._sweep[i])
            # (a mean weighted by the angle turned and forgotten per angle, as the bins are)
            f_pace = math.exp(-d * rate)
            w_pace = self._pace_w[slot] * f_pace + d
            self._pace_w[slot] = w_pace
            self._pace[slot] += d * (d - self._pace[slot]) / w_pace
            # re-classification: due every 1/REFRESH_PER_SPOKE period, at once after a reversal
            since = self._since[i] + d
            self._since[i] = since
            if ready[i]:
                due = math.inf if sgn != self._order_dir[i] else since - period / REFRESH_PER_SPOKE
                if due >= 0.0 and due > due_best:
                    due_best = due
                    due_wheel = i
        if due_wheel >= 0:  # one wheel a tick
            j = due_wheel
            self.refresh(j, float(direction[j]), float(sigma[j]), float(amp[j]), float(level[j]))

    def forget(self, i: int, factor: float) -> None:
        """Scale the memory of wheel ``i``'s template (of its current direction) by ``factor``:
        every bin's weight, its means and variances kept, so the next samples weigh that much
        more against what was learnt (a wheel off its gait, :mod:`rimless.detect.ours`)."""
        slot = self._slot[i]
        self._w[slot] = [w * factor for w in self._w[slot]]
        self._w2[slot] = [w * factor * factor for w in self._w2[slot]]

    def _learn(self, slot: int, j: int, wt: float, x: float, turned: float) -> None:
        # exponentially forgotten weighted mean and variance (West 1979) of bin j, forgetting
        # applied lazily: the weights decay by the angle turned since the bin was last updated
        stamp = self._stamp[slot]
        f = math.exp(-(turned - stamp[j]) * self._decay_per_rad)
        stamp[j] = turned
        weight = self._w[slot]
        wnew = weight[j] * f + wt
        mu = self._mu[slot]
        old = mu[j]
        new = old + wt * (x - old) / wnew
        var = self._var[slot]
        var[j] += wt * ((x - old) * (x - new) - var[j]) / wnew
        mu[j] = new
        weight[j] = wnew
        w2 = self._w2[slot]
        w2[j] = w2[j] * f * f + wt * wt

    def _classify(
        self, t: np.ndarray, th: np.ndarray, direction: float, scale: float, transfer: float
    ) -> np.ndarray:
        dip = scale / self.crossing_margin
        if direction < 0.0:
            rev = classify_template(
                t[::-1],
                th[::-1],
                crossing_scale_bins=scale,
                dip_scale_bins=dip,
                transfer_bins=transfer,
            )
            return rev[::-1]
        return classify_template(
            t, th, crossing_scale_bins=scale, dip_scale_bins=dip, transfer_bins=transfer
        )

    def refresh(self, i: int, direction: float, sigma: float, amp: float, level: float) -> None:
        """Classify wheel ``i``'s template (air level ``level``) in the order of rotation."""
        band = MAP_BAND_FRACTION * amp
        slot = 2 * i + (direction < 0.0)
        self._since[i] = 0.0
        self._order_dir[i] = direction
        f = np.exp((np.array(self._stamp[slot]) - self._turned[i]) * self._decay_per_rad)
        w = np.array(self._w[slot]) * f
        w_min = float(w.min())
        if w_min < MIN_VISITS:
            self._known[i] = False
            self._level_ok[i] = False
            return
        w_sq = np.array(self._w2[slot]) * f * f
        spread = np.sqrt(np.maximum(np.array(self._var[slot]), sigma * sigma))
        se = spread * np.sqrt(w_sq) / w
        # smoothed over neighbouring bins (circular): [1, 2, 1] / 4, noise x sqrt(6) / 4, or
        # wider where the template's noise needs it (smooth_template)
        mi = np.array(self._mu[slot])
        t, noise_factor, window = smooth_template(mi, se)
        self._smoothed[slot] = t.tolist()
        th = np.maximum((MAP_K_SIGMA * noise_factor) * se, band)
        self._th[slot] = th.tolist()
        self._flat_runs[slot] = None
        # the fit test's band: the template's own noise band at the [1, 2, 1] / 4 smoothing,
        # whatever smoothing the classification needed (a wider one narrows the band, and the
        # test would alarm on the noise it smooths away)
        self._th_fit[slot] = np.maximum((MAP_K_SIGMA * _SMOOTH_NOISE) * se, band).tolist()
        slope = max(amp, band, 1e-300) / self._sin_pin
        scale = self.crossing_margin * 2.0 / slope / self.bin_rad
        min_air = self.bins // AIR_LEVEL_BINS
        # a spoke transfer's step between two samples is spread over the bins one sample
        # sweeps, and by the smoothing over its window
        transfer = self._sweep[i] + window
        # no structure beyond the template's own noise: a wheel in the air, whatever the level
        if float(t.max() - t.min()) <= 2.0 * _median(th):
            self._labels[i] = [0] * self.bins
            self._decisive[i] = [w_min >= FLAT_VISITS] * self.bins
            self._known[i] = True
            self._level[i] = _median(t)
            self._level_ok[i] = True
            self.peak[i] = 0.0  # (no stance expected)
            return
        lab = self._classify(t - level, th, direction, scale, transfer)
        n_air = self.bins - int(np.count_nonzero(lab))
        if n_air < min_air:
            # too little air at the per-sample level: noise splits the air bins if that level is
            # off by a fraction of the band; the template's longest flat stretch, if long enough
            # to be air and within the band of the per-sample level (a flat stretch far from it
            # is a stance's flat end, e.g. the negative end of a synchronous gait's stance),
            # else the template's median (a symmetric contact curve without air has its median
            # at the air level)
            # (longer than a contact curve can stay in the band where it is widest)
            band_th = _median(th)
            flat = _flat_level(t, self._flat_run(slot, t, th), min_bins=scale * float(th.max()))
            if flat is not None and abs(flat - level) > band_th:
                flat = None
            if flat is None:
                # a flat stretch longer than a stance's half from the foot upright to liftoff
                # can be (pi / n, half the spoke period) is the air wherever its level is: the
                # per-sample level is then locked off the air (it follows the decisions)
                flat = _flat_level(
                    t, self._flat_run(slot, t, th), min_bins=FLAT_FAR_SPAN * self.bins
                )
            if flat is None:
                # a flat bottom at zero or above: the air of a contact bump without a negative end
                # (below zero too while the other wheels carry the load when this one is at its
                # lowest: a sensor offset larger than the friction current, not a stance's
                # negative end, which a synchronous gait's wheels all reach together)
                floor = -math.inf if self.load_elsewhere[i] else 0.0
                flat = _low_flat_level(
                    t,
                    th,
                    self._flat_run(slot, t, th),
                    min_bins=LOW_FLAT_FRACTION * self.bins,
                    floor=floor,
                )
            alt = _median(t) if flat is None else flat
            lab2 = self._classify(t - alt, th, direction, scale, transfer)
            n_air2 = self.bins - int(np.count_nonzero(lab2))
            if n_air2 >= min_air:
                lab, n_air = lab2, n_air2
        # the air level seen by the template itself (the per-sample one follows the decisions)
        if n_air >= min_air:
            level = _median(t[lab == 0])
            lab = self._classify(t - level, th, direction, scale, transfer)
            self._level[i] = level
            self._level_ok[i] = True
        else:
            self._level_ok[i] = False
        # an air label is decisive where a standing spoke would have shown: the band is narrow
        # against the template's own amplitude, or the template has no structure at all
        a_t = float(np.abs(t - level).max())
        self.peak[i] = a_t
        self._decisive[i] = ((lab == 1) | (th <= AIR_FRACTION * a_t)).tolist()
        self._labels[i] = lab.tolist()
        self._known[i] = True
