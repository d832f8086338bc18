"""Shrinking long traces for display without losing what a reader looks for.

A campaign report holds hundreds of recordings; a 10-minute recording at 100 Hz has 60 000
samples per signal. Plotting every sample would make the report hundreds of megabytes and slow
to open, so continuous signals are reduced by *min-max decimation* (each of ``max_points / 2``
equal buckets keeps its smallest and largest sample, in time order: every peak, the thing the
thesis's figures are read for, survives), and 0/1 or -1/0/+1 signals are reduced exactly to
their change points (drawn as steps, ``line_shape="hv"``).
"""

from __future__ import annotations

import itertools

import numpy as np

from rimless._typing import ArrayLike, FloatArray

__all__ = ["minmax_decimate", "step_changes"]


def minmax_decimate(
    time_s: ArrayLike, values: ArrayLike, *, max_points: int
) -> tuple[FloatArray, FloatArray]:
    """Keep at most ``max_points`` samples: each bucket's minimum and maximum, in time order.

    Args:
        time_s: sample times, 1-D, increasing.
        values: the signal, same length (NaN allowed: a bucket of NaN keeps one NaN, a gap).
        max_points: the largest number of samples returned (>= 4).

    Returns:
        ``(time_s, values)`` of the kept samples. Short signals are returned unchanged; the
        first and last sample are always kept.
    """
    t = np.asarray(time_s, dtype=np.float64)
    y = np.asarray(values, dtype=np.float64)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"time_s and values must be 1-D of one length, got {t.shape}, {y.shape}")
    if max_points < 4:
        raise ValueError(f"max_points must be >= 4, got {max_points}")
    n = t.shape[0]
    if n <= max_points:
        return t.copy(), y.copy()
    n_buckets = (max_points - 2) // 2
    edges = np.linspace(1, n - 1, n_buckets + 1).astype(np.int64)
    keep = [np.array([0, n - 1], dtype=np.int64)]
    finite = np.where(np.isfinite(y), y, np.nan)
    for lo, hi in itertools.pairwise(edges):
        if hi <= lo:
            continue
        seg = finite[lo:hi]
        if np.all(np.isnan(seg)):
            keep.append(np.array([lo], dtype=np.int64))
            continue
        keep.append(np.array([lo + np.nanargmin(seg), lo + np.nanargmax(seg)], dtype=np.int64))
    idx = np.unique(np.concatenate(keep))
    return t[idx], y[idx]


def step_changes(time_s: ArrayLike, values: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The samples where a piecewise-constant signal changes, plus the first and the last.

    Drawn with ``line_shape="hv"`` the result is exactly the original step signal (NaN, for
    samples that are masked, counts as a value of its own).
    """
    t = np.asarray(time_s, dtype=np.float64)
    y = np.asarray(values, dtype=np.float64)
    if t.shape != y.shape or t.ndim != 1:
        raise ValueError(f"time_s and values must be 1-D of one length, got {t.shape}, {y.shape}")
    n = t.shape[0]
    if n <= 2:
        return t.copy(), y.copy()
    a, b = y[1:], y[:-1]
    changed = ~((a == b) | (np.isnan(a) & np.isnan(b)))
    idx = np.concatenate(([0], 1 + np.flatnonzero(changed), [n - 1]))
    idx = np.unique(idx)
    return t[idx], y[idx]
