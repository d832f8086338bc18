"""Offline refinement of the stance edges of a 0/1 contact sequence by the current around them.

The online detector places a liftoff or touchdown where it predicts or first sees it
(:mod:`rimless.detect.ours`). Offline the current after an edge is known too, so each edge is
moved to where the current says it is, within :data:`EDGE_WINDOW_S` of it:

- a liftoff (1 -> 0 at sample ``k``) to just after the last sample of the window
  ``[k - w, k + w)`` whose direction-normalised residual is off the air level by more than the
  threshold (if none is, to the window's start: the foot had already left);
- a touchdown (0 -> 1 at ``k``) to the first sample of the window that is above the air level
  by more than the threshold (if none is, it stays).

A window stays within the stance and the air phase on either side of its edge. A stance that
shows no load within its window is removed; an air phase is never closed (at least one of its
samples stays air). The residual is ``sgn(w) (I - b)``, ``b``
the median current over the sequence's air samples turning in the same direction, averaged
over :data:`EDGE_SMOOTHING_SAMPLES` centred samples; the threshold is
:data:`EDGE_THRESHOLD_FRACTION` of its :data:`EDGE_AMPLITUDE_QUANTILE` quantile over the
contact samples. Where that threshold is not :data:`EDGE_MIN_RESOLUTION` times the residual's
noise (the scaled median absolute deviation over the air samples), the current cannot place
an edge to that precision, and the sequence is returned as it is.

Measured on the benchmark suite's driving cases, ``ours`` offline, gain 1 / 0.1 (development
script, 2026-12-14): accuracy 0.916 / 0.868 -> 0.927 / 0.868, false touchdowns at gain 1
0.068 -> 0.058 (gain 0.1 unchanged: its noise fails the resolution test on every wheel); see
``docs/detection.md``.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.ndimage import uniform_filter1d

from rimless._typing import ArrayLike, UInt8Array
from rimless.signal.median import MAD_TO_SIGMA

__all__ = [
    "EDGE_AMPLITUDE_QUANTILE",
    "EDGE_MIN_RESOLUTION",
    "EDGE_SMOOTHING_SAMPLES",
    "EDGE_THRESHOLD_FRACTION",
    "EDGE_WINDOW_S",
    "refine_edges",
    "snap_edges",
]

EDGE_WINDOW_S = 0.05
"""How far an edge may move, s, either way (5 samples at 100 Hz: a liftoff's current lags the
load by 1-2 samples, and the map's learnt liftoff angle is off by up to 5)."""
EDGE_THRESHOLD_FRACTION = 0.1
"""The residual that counts as load, as a fraction of the contact amplitude (the map's own band
floor, :data:`rimless.detect.phasemap.MAP_BAND_FRACTION`)."""
EDGE_AMPLITUDE_QUANTILE = 0.9
"""The quantile of ``|residual|`` over the contact samples taken as the contact amplitude."""
EDGE_MIN_RESOLUTION = 2.0
"""The threshold must be at least this many noise standard deviations, else nothing moves."""
EDGE_SMOOTHING_SAMPLES = 3
"""Centred moving average of the residual, samples."""
_MIN_SAMPLES = 50  # fewest air and contact samples to take the statistics from


def snap_edges(
    residual: ArrayLike, contact: ArrayLike, *, threshold: float, window_samples: int
) -> UInt8Array:
    """Each edge of ``contact`` moved within ``window_samples`` to where ``residual`` (the
    direction-normalised current less the air level) leaves or reaches ``threshold``.

    See the module docstring for the rule. 1-D arrays of one wheel; returns a new array.
    """
    r = np.asarray(residual, dtype=np.float64)
    z = np.asarray(contact, dtype=np.uint8)
    out = z.copy()
    n = int(z.size)
    w = int(window_samples)
    if n < 2 or w < 1:
        return out
    step = np.diff(z.astype(np.int8))
    liftoffs = np.flatnonzero(step == -1) + 1
    touchdowns = np.flatnonzero(step == 1) + 1
    loaded = np.abs(r) > threshold
    pushed = r > threshold
    for k in liftoffs.tolist():
        at = int(np.searchsorted(touchdowns, k))
        # within the stance and the air after it (whose last sample is kept)
        start = max(k - w, int(touchdowns[at - 1]) if at else 0)
        stop = min(k + w, int(touchdowns[at]) - 1 if at < touchdowns.size else n)
        if stop <= start:
            continue
        hits = np.flatnonzero(loaded[start:stop])
        j = start + int(hits[-1]) + 1 if hits.size else start
        if j > k:
            out[k:j] = 1
        else:
            out[j:k] = 0
    # (then the touchdowns of the stances left, their windows bounded by the liftoffs as moved)
    step = np.diff(out.astype(np.int8))
    liftoffs = np.flatnonzero(step == -1) + 1
    touchdowns = np.flatnonzero(step == 1) + 1
    for k in touchdowns.tolist():
        at = int(np.searchsorted(liftoffs, k))
        # within the air before it (whose first sample is kept) and the stance
        start = max(k - w, int(liftoffs[at - 1]) + 1 if at else 0)
        end = int(liftoffs[at]) if at < liftoffs.size else n
        stop = min(k + w, end)
        if stop <= start:
            continue
        hits = np.flatnonzero(pushed[start:stop])
        # (no push at all in a stance the window spans: it is removed)
        j = start + int(hits[0]) if hits.size else (end if stop == end else k)
        if j < k:
            out[j:k] = 1
        else:
            out[k:j] = 0
    return out


def refine_edges(
    current: ArrayLike,
    velocity_rad_s: ArrayLike,
    contact: ArrayLike,
    enabled: ArrayLike,
    *,
    sample_rate_hz: float,
    deadband_rad_s: float,
) -> UInt8Array:
    """One wheel's offline contact sequence with its edges refined by its current.

    ``current`` in any scale and offset (the statistics are the sequence's own), the wheel's
    ``velocity_rad_s`` (its sign is the direction of rotation), the 0/1 ``contact`` and the
    ``enabled`` flags (disabled samples keep their decision and give no statistics); below
    ``deadband_rad_s`` (rad/s; :mod:`rimless.detect.ours` passes its state machine's) the
    direction of rotation is held and no air level is taken. Returns
    ``contact`` unchanged where the statistics are missing or the noise is too large (module
    docstring).
    """
    i = np.asarray(current, dtype=np.float64)
    v = np.asarray(velocity_rad_s, dtype=np.float64)
    z = np.asarray(contact, dtype=np.uint8)
    en = np.asarray(enabled, dtype=bool)
    direction = _held_direction(v, deadband_rad_s)
    air = (z == 0) & en & (np.abs(v) > deadband_rad_s)
    touch = (z == 1) & en
    if np.count_nonzero(air) < _MIN_SAMPLES or np.count_nonzero(touch) < _MIN_SAMPLES:
        return z.copy()
    residual = np.empty_like(i)
    overall = float(np.median(i[air]))
    for sign in (1.0, -1.0):
        own = direction == sign
        both = air & own
        level = float(np.median(i[both])) if np.count_nonzero(both) >= _MIN_SAMPLES else overall
        residual[own] = sign * (i[own] - level)
    residual = uniform_filter1d(residual, EDGE_SMOOTHING_SAMPLES, mode="nearest")
    quiet = residual[air]
    noise = MAD_TO_SIGMA * float(np.median(np.abs(quiet - np.median(quiet))))
    amplitude = float(np.quantile(np.abs(residual[touch]), EDGE_AMPLITUDE_QUANTILE))
    threshold = EDGE_THRESHOLD_FRACTION * amplitude
    if not (threshold > 0.0 and threshold >= EDGE_MIN_RESOLUTION * noise):
        return z.copy()
    window = max(1, math.floor(EDGE_WINDOW_S * sample_rate_hz + 0.5))
    out = snap_edges(residual, z, threshold=threshold, window_samples=window)
    out[~en] = z[~en]
    return out


def _held_direction(velocity_rad_s: np.ndarray, deadband_rad_s: float) -> np.ndarray:
    # +-1 per sample: the sign of the velocity, held through the deadband around 0 (+1 before
    # the wheel first turns)
    moving = np.abs(velocity_rad_s) > deadband_rad_s
    last = np.where(moving, np.arange(velocity_rad_s.size), -1)
    np.maximum.accumulate(last, out=last)
    signs = np.where(last >= 0, np.sign(velocity_rad_s[np.maximum(last, 0)]), 1.0)
    return np.asarray(signs, dtype=np.float64)
