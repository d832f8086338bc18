"""Classification of a gait-phase template: which of its bins are contact, and its air level.

A *template* is one wheel's direction-normalised current ``x = sgn(w) I`` averaged per bin over
the spoke angle, bins in the order of rotation, circular (:mod:`rimless.detect.phasemap` learns
it). Its classification uses the same physics as the per-sample state machine of
:mod:`rimless.detect.ours`, relative to the air level: the air is the band around it; a
standing spoke is above or below it; a short band crossed from above to below is the foot
upright (contact); a stance whose negative end is within the band (noise, or the load taken
over by the other wheels) is closed by a change-of-mean test after the upright
(:func:`classify_template`). The air level itself, when the one passed in leaves too little
air, is the level of the template's longest flat stretch (:func:`flat_level`), of its flat
bottom that does not descend in the order of rotation (:func:`low_flat_level`: the air
phases of a wheel that leaves the ground; the tail of a gravity curve's descent is a ramp down,
:func:`run_descends`), or of a flat stretch at a level known
from elsewhere (:func:`flat_level_near`). A template noisier than its structure is smoothed
over more bins first (:func:`smooth_template`).

Plain functions over arrays (numpy and scipy only); every constant is relative to the
template's own noise band, amplitude or bin count.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import convolve1d
from scipy.signal import savgol_coeffs

__all__ = [
    "MAP_K_SIGMA",
    "NEGATIVE_END_DEPTH",
    "NEGATIVE_END_DESCENT",
    "RAMP_DESCENT",
    "SMOOTH_BAND_FRACTION",
    "SMOOTH_NOISE",
    "SMOOTH_WINDOWS",
    "classify_template",
    "flat_level",
    "flat_level_near",
    "flat_run_level",
    "grow_into_loud_air",
    "longest_flat_run",
    "low_flat_level",
    "low_flat_run_level",
    "quiet_flat_run_level",
    "run_descends",
    "small_median",
    "smooth_template",
]

RAMP_HALF_FRACTION = 0.25
"""With ``throughout`` (:func:`run_descends`), a stretch is a ramp only if each half of it
descends by more than this fraction of the whole's required descent (dimensionless). A straight
ramp's halves each give half; a gravity tail that flattens towards its lowest falls less in its
second half (a synchronous gait at 0.25 rad/s: between 0.4 and 0.5 of it), hence a quarter.
From 0.1 to 0.5 the benchmark's figures move by about 0.001 (``docs/detection-log.md``,
2026-12-24, 18-21 UTC)."""
MAP_K_SIGMA = 4.0
"""A template bin is out of the band beyond this many of its own noise sigmas (the template is
classified all its bins at a time, so a stricter quantile than the per-sample ``K_SIGMA`` of
:mod:`rimless.detect.ours`: P(|N| > 4) = 6e-5 per bin)."""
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
SMOOTH_BAND_FRACTION = 0.15
"""The template is smoothed over more bins (:func:`smooth_template`) until its noise band is at
most this fraction of its structure (the range of the template smoothed over a third of the
spoke period): a template whose noise is comparable with its contact bump (current gain 0.1, a
few visits) is otherwise split into runs of noise."""
SMOOTH_WINDOWS = (5, 9, 17, 33)
"""The Savitzky-Golay (order 2) windows tried, in bins; the last one also measures the
structure (a third of the spoke period at 96 bins). Five bins pass more noise (a factor of 0.70)
than ``[1, 2, 1] / 4`` (0.61), so at 96 bins 5 is never chosen; it is the widest window, and so
the fallback, only for templates of 5 to 8 bins."""
SMOOTH_NOISE = math.sqrt(6.0) / 4.0
"""The factor by which the ``[1, 2, 1] / 4`` smoothing scales independent noise per bin."""
QUIET_CONTRAST = 2.0
"""A flat stretch is quiet (:func:`quiet_flat_run_level`) if the median spread of the other bins
over their visits is more than this many times its own, and an air bin is loud
(:func:`grow_into_loud_air`) if its spread is more than this many times the air's median
(dimensionless). On the benchmark suite 1.5, 2 and 3 select the same quiet stretches; with
the loud bins as well they give its driving cases 0.9215 / 0.9214 / 0.9207 at gain 1, the
probe 0.8702 / 0.8703 / 0.8704 (``docs/detection-log.md``, 2026-12-25, 02-03 UTC)."""
QUIET_NOISE = 2.0
"""... and if that spread is more than this many per-sample noise standard deviations
(dimensionless): where the sensor noise dominates every bin's spread (current gain 0.1), the
spread tells nothing. 1 and 2 select the same quiet stretches on the benchmark suite; with the
loud bins as well, 1 / 1.5 / 2 / 3 give its driving cases 0.9201 / 0.9209 / 0.9214 / 0.9212 at
gain 1 and the probe 0.8703 / 0.8704 / 0.8703 / 0.8700. The air is
quiet (:func:`grow_into_loud_air`) if its median spread is at most this many: a wheel whose
air varies from visit to visit (a hopping gait: 3 to 8 deviations) shows load nowhere by its
spread."""


def _rotation(b: int) -> tuple[np.ndarray, np.ndarray]:
    # index arrays of the circular neighbours (cached per bin count)
    got = _NEIGHBOURS.get(b)
    if got is None:
        idx = np.arange(b)
        got = ((idx - 1) % b, (idx + 1) % b)
        _NEIGHBOURS[b] = got
    return got


_NEIGHBOURS: dict[int, tuple[np.ndarray, np.ndarray]] = {}


def _coefficients(window: int) -> np.ndarray:
    # the Savitzky-Golay (order 2) smoothing coefficients over `window` bins, in convolution
    # order (cached per window: scipy.signal.savgol_filter computes them by least squares on
    # every call, which cost about a third of a template's classification)
    got = _COEFFICIENTS.get(window)
    if got is None:
        got = np.asarray(savgol_coeffs(window, 2), dtype=np.float64)
        got.setflags(write=False)
        _COEFFICIENTS[window] = got
    return got


_COEFFICIENTS: dict[int, np.ndarray] = {}


def _savgol_wrap(values: np.ndarray, window: int) -> np.ndarray:
    # scipy.signal.savgol_filter(values, window, 2, mode="wrap"), bit for bit: the same
    # coefficients, convolved circularly as it does (scipy.ndimage.convolve1d)
    out: np.ndarray = convolve1d(values, _coefficients(window), mode="wrap")
    return out


def _noise_factor(window: int) -> float:
    # the factor by which a Savitzky-Golay (order 2) smoothing over `window` bins scales white
    # noise: the root sum of squares of its coefficients
    got = _NOISE_FACTORS.get(window)
    if got is None:
        got = float(np.sqrt(np.sum(_coefficients(window) ** 2)))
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
        return base, SMOOTH_NOISE, 3
    se_med = small_median(se)
    wide = _savgol_wrap(mean, windows[-1])
    allowed = SMOOTH_BAND_FRACTION * float(wide.max() - wide.min())
    if MAP_K_SIGMA * SMOOTH_NOISE * se_med <= allowed:
        return base, SMOOTH_NOISE, 3
    window = next(
        (w for w in windows if MAP_K_SIGMA * _noise_factor(w) * se_med <= allowed), windows[-1]
    )
    if window == windows[-1]:
        return wide, _noise_factor(window), window
    smoothed = _savgol_wrap(mean, window)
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


def _descends(
    values: list[float], start: int, stop: int, by: float, *, throughout: bool = False
) -> bool:
    # the mean of the last third of bins [start, stop) (circularly) below the mean of the first
    # third by more than `by`; `throughout`: and the middle third's mean below the first's and
    # above the last's, each by more than RAMP_HALF_FRACTION of `by`
    b = len(values)
    k = max((stop - start) // 3, 1)

    def mean(at: int) -> float:
        return sum(values[j % b] for j in range(at, at + k)) / k

    first, last = mean(start), mean(stop - k)
    if not throughout:
        return first - last > by
    middle = mean(start + (stop - start - k) // 2)
    half = RAMP_HALF_FRACTION * by
    return first - last > by and first - middle > half and middle - last > half


def flat_level(template: np.ndarray, threshold: np.ndarray, *, min_bins: float) -> float | None:
    """The level of the template's longest flat stretch, if it is longer than ``min_bins``.

    A candidate level is every bin's value; its stretch is the longest circular run of bins
    within ``threshold`` of it. The air is the level the current returns to between stances
    and holds for longer than a contact curve can stay in a band (which it crosses within the
    crossing angle), so the longest such run, if longer than that (``min_bins``), is the air;
    its level is the median of the template over the run. None if no run is long enough (a
    gait without air, e.g. synchronous).
    """
    return flat_run_level(template, longest_flat_run(template, threshold), min_bins=min_bins)


def flat_run_level(template: np.ndarray, run: np.ndarray, *, min_bins: float) -> float | None:
    """:func:`flat_level`, given the template's longest flat run (:func:`longest_flat_run`)."""
    return None if run.size <= min_bins else small_median(template[run])


def longest_flat_run(template: np.ndarray, threshold: np.ndarray) -> np.ndarray:
    """The bins of the template's longest circular run within ``threshold`` of one bin's value
    (:func:`flat_level`)."""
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
    template: np.ndarray,
    threshold: np.ndarray,
    *,
    min_bins: float,
    floor: float = 0.0,
    forward: bool = True,
    throughout: bool = False,
) -> float | None:
    """The level of the template's longest flat stretch if it is the air at the bottom.

    The stretch (:func:`flat_level`) must span more than ``min_bins``, lie at the template's
    minimum (within two median band half-widths of it), not descend along it in the order of
    rotation (:func:`run_descends` by half a band half-width, ``forward`` the direction: the
    tail of a gravity curve's descent is a ramp down within the band; the air may rise at its
    end into a touchdown that ramps in) and be above zero (the template is the
    direction-normalised current: in the air the drive supplies the friction torque,
    ``sgn(w) I > 0``; a flat stretch below zero is the load driving the wheel, a stance's
    negative end with the load shared by the other wheels), or above ``floor`` if that is
    lower (``ours`` passes the band below the other wheels' air levels: a sensor offset can put
    the air below zero). The air phases of a wheel that leaves the ground sit there; a wheel
    that never leaves it follows the gravity curve and has no long flat bottom. With
    ``throughout`` the stretch is a ramp only if it descends all along it (:func:`run_descends`;
    ``ours`` passes it for a wheel whose load the other wheels carry while its current is at
    its lowest, a tripod's: on rough ground its liftoffs spread over the angle and smear the
    start of the air into a descent, while a gravity ramp falls all along). None otherwise.
    """
    return low_flat_run_level(
        template,
        threshold,
        longest_flat_run(template, threshold),
        min_bins=min_bins,
        floor=floor,
        forward=forward,
        throughout=throughout,
    )


def low_flat_run_level(
    template: np.ndarray,
    threshold: np.ndarray,
    run: np.ndarray,
    *,
    min_bins: float,
    floor: float,
    forward: bool = True,
    throughout: bool = False,
) -> float | None:
    """:func:`low_flat_level`, given the template's longest flat run (:func:`longest_flat_run`)."""
    if run.size <= min_bins:
        return None
    flat = small_median(template[run])
    band = small_median(threshold)
    if (
        run_descends(template, run, by=0.5 * band, forward=forward, throughout=throughout)
        or flat > float(template.min()) + 2.0 * band
        or flat <= min(floor, 0.0)
    ):
        return None
    return flat


def quiet_flat_run_level(
    template: np.ndarray,
    threshold: np.ndarray,
    run: np.ndarray,
    spread: np.ndarray,
    *,
    min_bins: float,
    noise: float,
    forward: bool = True,
) -> float | None:
    """The level of the template's longest flat run if it is the air by its quietness.

    ``spread`` is each bin's standard deviation over its visits (the current's, not the mean's)
    and ``noise`` the per-sample noise standard deviation. In the air the current is friction
    and sensor noise, the same at every visit; in a stance it carries the load, which varies
    from stance to stance with the ground and with the share the other wheels take (rough
    ground: the air's spread at the sensor noise, the stance's three to ten times it). So the
    run (:func:`longest_flat_run`) is the air, wherever its level, if it spans more than
    ``min_bins``, does not descend in the order of rotation (:func:`run_descends` by half a
    median band half-width: a gravity tail), and the median spread of the other bins is more
    than ``QUIET_CONTRAST`` times its own and more than ``QUIET_NOISE`` times ``noise``. A
    regular gait on flat ground, whose stances repeat, or a current whose sensor noise buries
    the load's variation, gives no such contrast: None. This finds the air *above* a level
    locked off it too (a stance that brakes the wheel, its current below the air throughout),
    where the flat-bottom rules (:func:`low_flat_level`) look only below.
    """
    if run.size <= min_bins or run.size >= template.size:
        return None
    if run_descends(template, run, by=0.5 * small_median(threshold), forward=forward):
        return None
    inside = np.zeros(template.size, dtype=bool)
    inside[run] = True
    quiet = small_median(spread[inside])
    loud = small_median(spread[~inside])
    if loud <= QUIET_CONTRAST * quiet or loud <= QUIET_NOISE * noise:
        return None
    return small_median(template[run])


def grow_into_loud_air(
    labels: np.ndarray, spread: np.ndarray, *, noise: float, min_bins: float = 0.0
) -> np.ndarray:
    """The template's contact labels grown into the loud air bins beside them.

    ``labels`` are a classification's 0/1 labels (circular), ``spread`` each bin's standard
    deviation over its visits (the current's) and ``noise`` the per-sample noise standard
    deviation. The air's current is friction and sensor noise, the same at every visit: where
    the air bins' median spread is at most ``QUIET_NOISE`` noise deviations, an air bin whose
    spread is more than ``QUIET_CONTRAST`` times that and more than ``QUIET_NOISE`` deviations
    has carried a load at some of its visits. Beside a stance that is a touchdown or a liftoff
    whose angle varies from stride to stride (rough ground), which the mean over the visits
    puts inside the band. Such bins become contact wherever they touch a contact run, out to
    the first quiet bin, unless the stretch grown is no longer than ``min_bins`` (``PhaseMap``
    passes the bins one sample sweeps plus one: a sharp step at one angle fills its bin from
    one side or the other from visit to visit, and that bin is loud too). A wheel whose air is
    loud throughout (it hops), or whose sensor noise hides the load's variation, is left as it
    is. Returns new labels (the input is not changed).
    """
    out = np.array(labels, dtype=np.uint8)
    air = out == 0
    if not air.any() or not (~air).any():
        return out
    ref = small_median(spread[air])
    if ref > QUIET_NOISE * noise:
        return out
    loud = air & (spread > QUIET_CONTRAST * ref) & (spread > QUIET_NOISE * noise)
    if not loud.any():
        return out
    # each circular run of loud bins (bounded by quiet air or by contact) that touches a
    # contact bin at either end is grown whole, if longer than min_bins (loud is not all
    # True: some bins are contact)
    b = out.size
    for run in _circular_runs(loud):
        if run.size <= min_bins:
            continue
        if labels[(run[0] - 1) % b] == 1 or labels[(run[-1] + 1) % b] == 1:
            out[run] = 1
    return out


def flat_level_near(
    template: np.ndarray,
    threshold: np.ndarray,
    *,
    level: float,
    min_bins: float,
    forward: bool = True,
) -> float | None:
    """The level of the template's longest stretch within its band of ``level``, if it is
    flat and longer than ``min_bins``.

    The stretch is the longest circular run of bins with ``|template - level| <= threshold``;
    it must span more than ``min_bins`` and not descend along it in the order of rotation
    (:func:`run_descends` by half a median band half-width, ``forward`` the direction: a
    gravity curve crosses the level as a ramp down). ``ours`` asks it for the other wheels'
    air level when a wheel's own has locked off the air and its template has no flat bottom (a
    wheel nearly always in contact whose short air phases still return to the level the other
    wheels' air has). None otherwise.
    """
    near = np.abs(template - level) <= threshold
    run = _longest_run(near)
    if run is None or run.size <= min_bins:
        return None
    if run_descends(template, run, by=0.5 * small_median(threshold), forward=forward):
        return None
    return small_median(template[run])


def _longest_run(mask: np.ndarray) -> np.ndarray | None:
    # the bins of the longest circular run of True in mask (None if there is none, or if all
    # are True: then there is no run, the whole circle is one level)
    if mask.all():
        return None
    runs = _circular_runs(mask)
    return max(runs, key=len) if runs else None  # (the first of the longest)


def _circular_runs(mask: np.ndarray) -> list[np.ndarray]:
    # the bins of every maximal circular run of True in mask (not all True), each in the
    # order of increasing bins across the wrap, the runs in that order from the first False
    if not mask.any():
        return []
    b = int(mask.size)
    shift = int(np.flatnonzero(~mask)[0])  # a run cannot wrap over this bin
    rolled = np.concatenate((mask[shift:], mask[:shift])).view(np.int8)
    edges = np.flatnonzero(np.diff(np.concatenate(([0], rolled, [0]))))
    return [
        (np.arange(start, stop) + shift) % b
        for start, stop in zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True)
    ]


def run_descends(
    template: np.ndarray, run: np.ndarray, *, by: float, forward: bool, throughout: bool = False
) -> bool:
    """Whether the template falls along ``run`` in the order of rotation: its mean over the
    first third of the run the wheel visits exceeds that over the last third by more than
    ``by`` (and, if ``throughout``, the middle third's mean is below the first's and above the
    last's, each by more than ``RAMP_HALF_FRACTION`` of ``by``).

    ``run`` is consecutive bins in increasing order (circular); the wheel visits them in that
    order if ``forward``, else in the reverse order. Only a descent is a gravity curve: after
    the foot passes upright the gravity torque falls until liftoff or the next spoke's
    touchdown, so a stance's negative end, or a shallow curve that never leaves the ground,
    descends along a flat-looking stretch. The air does not, and may rise at its end: a
    touchdown whose load ramps in (a tripod taking over from the other group). Before
    2026-12-24 any difference counted, and the air of a five-spoke tripod whose next stance
    ramps in was taken for a ramp (``docs/detection-log.md``, 2026-12-24, 03-05 UTC). The air
    may also fall at its start, where liftoffs spread over the angle (rough ground) leave some
    of the stance's end in the first bins; a ramp falls all along, which ``throughout`` asks
    (``docs/detection-log.md``, 2026-12-24, 18-21 UTC).
    """
    # (the same test as classify_template's on a run given in the order of rotation: turning
    # backwards, the wheel visits the reversed template's bins in increasing order)
    if forward:
        values, start = template.tolist(), int(run[0])
    else:
        values, start = template[::-1].tolist(), template.size - 1 - int(run[-1])
    return _descends(values, start, start + run.size, by, throughout=throughout)


def small_median(values: np.ndarray) -> float:
    """``np.median``'s value, without its overhead on small arrays."""
    s = np.sort(values)
    h = s.size // 2
    return float(s[h]) if s.size % 2 else 0.5 * (float(s[h - 1]) + float(s[h]))
