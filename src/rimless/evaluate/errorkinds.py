"""Wrong contact decisions by kind: late or early edges, gaps, missed and false stances.

Accuracy counts wrong samples; it does not say what is wrong. A run of consecutive wrong
decisions is told by the ground truth just before and just after it: air published inside a
stance is a late touchdown if the truth before it is air and after it contact, an early
liftoff if the other way round, an air gap in a stance with contact on both sides, a missed
stance with air on both; contact published in the air likewise an early touchdown, a late
liftoff, a bridged air gap or a false stance. Edge errors are where the current lags or leads
the truth's load threshold; gaps and whole stances are the detector's own. Run lengths tell a
sample's jitter from a stance held through an air phase (``benchmarks/devloop.py errors``).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rimless._typing import IntArray
from rimless.errors import RimlessError

__all__ = ["ERROR_KINDS", "ERROR_LENGTHS_SAMPLES", "error_kind_counts"]

ERROR_KINDS = (
    "touchdown late",
    "liftoff early",
    "air gap in a stance",
    "stance missed",
    "touchdown early",
    "liftoff late",
    "air gap bridged",
    "false stance",
)
"""The rows of :func:`error_kind_counts`: the first four publish air in contact, the last four
contact in the air (module docstring)."""
ERROR_LENGTHS_SAMPLES = (3, 10, 30)
"""The default length bins of :func:`error_kind_counts`, samples: the longest run of each but
the last column (1-3, 4-10, 11-30, longer)."""


def error_kind_counts(
    truth: npt.ArrayLike,
    detected: npt.ArrayLike,
    observable: npt.ArrayLike,
    *,
    lengths: tuple[int, ...] = ERROR_LENGTHS_SAMPLES,
) -> IntArray:
    """One wheel's wrong decisions on its observable samples, by kind and run length.

    Returns an integer array, a row per :data:`ERROR_KINDS` and a column per length bin (``k``
    runs no longer than ``lengths[k]``, the last column the longer ones): each run of
    consecutive wrong observable samples of one kind adds its length to its cell, so the array
    sums to the wrong observable samples. A run is told by the truth just before and just
    after it; where it reaches an unobservable sample or an end of the recording, the truth
    inside the run stands in for that side (no evidence of an edge there).
    """
    hit = np.asarray(truth, dtype=bool)
    got = np.asarray(detected, dtype=bool)
    obs = np.asarray(observable, dtype=bool)
    if not hit.shape == got.shape == obs.shape or hit.ndim != 1:
        raise RimlessError("error_kind_counts: truth, detected and observable must be 1-D, alike")
    if list(lengths) != sorted(set(lengths)) or (lengths and lengths[0] < 1):
        raise RimlessError(f"error_kind_counts: lengths must rise from 1 or more, got {lengths}")
    n = hit.size
    counts: IntArray = np.zeros((len(ERROR_KINDS), len(lengths) + 1), dtype=np.int64)
    wrong = obs & (got != hit)
    for published in (False, True):
        run = (wrong & (got == published)).astype(np.int8)
        step = np.diff(np.concatenate(([0], run, [0])))
        starts, stops = np.flatnonzero(step == 1), np.flatnonzero(step == -1)
        inside = not published  # (the truth inside a run of wrong `published` decisions)
        before = np.full(starts.size, inside)
        seen = starts > 0
        seen[seen] = obs[starts[seen] - 1]
        before[seen] = hit[starts[seen] - 1]
        after = np.full(stops.size, inside)
        seen = stops < n
        seen[seen] = obs[stops[seen]]
        after[seen] = hit[stops[seen]]
        # the row within the kind's four: air before and contact after, contact and air,
        # contact on both sides, air on both
        side = np.where(before, np.where(after, 2, 1), np.where(after, 0, 3))
        length = stops - starts
        column = np.searchsorted(np.asarray(lengths, dtype=np.int64), length, side="left")
        np.add.at(counts, (side + (4 if published else 0), column), length)
    return counts
