"""Display decimation keeps every extreme and reproduces step signals exactly."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rimless.report import minmax_decimate, step_changes


def test_short_signal_unchanged() -> None:
    t = np.arange(10.0)
    y = np.sin(t)
    tt, yy = minmax_decimate(t, y, max_points=100)
    np.testing.assert_array_equal(tt, t)
    np.testing.assert_array_equal(yy, y)


def test_bounded_and_keeps_global_extremes_and_ends() -> None:
    rng = np.random.default_rng(1)
    t = np.linspace(0.0, 100.0, 50_001)
    y = rng.standard_normal(t.size)
    y[12_345] = 50.0
    y[40_001] = -50.0
    tt, yy = minmax_decimate(t, y, max_points=500)
    assert tt.size <= 500
    assert np.all(np.diff(tt) > 0)
    assert yy.max() == 50.0
    assert yy.min() == -50.0
    assert tt[0] == t[0]
    assert tt[-1] == t[-1]
    # every kept sample is a real sample
    idx = np.searchsorted(t, tt)
    np.testing.assert_array_equal(y[idx], yy)


def test_every_bucket_extreme_kept() -> None:
    """Independent oracle: the max of any bucket of the decimation is in the output."""
    rng = np.random.default_rng(2)
    n = 10_000
    t = np.arange(n, dtype=float)
    y = rng.standard_normal(n)
    tt, _ = minmax_decimate(t, y, max_points=202)
    edges = np.linspace(1, n - 1, 101).astype(int)
    kept = set(tt.astype(int).tolist())
    for lo, hi in itertools.pairwise(edges):
        assert lo + int(np.argmax(y[lo:hi])) in kept
        assert lo + int(np.argmin(y[lo:hi])) in kept


def test_rejects_bad_input() -> None:
    with pytest.raises(ValueError, match="max_points"):
        minmax_decimate(np.arange(10.0), np.arange(10.0), max_points=2)
    with pytest.raises(ValueError, match="one length"):
        minmax_decimate(np.arange(10.0), np.arange(9.0), max_points=20)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.sampled_from([0.0, 1.0, np.nan]), min_size=0, max_size=200))
def test_step_changes_reconstruct_exactly(values: list[float]) -> None:
    y = np.asarray(values, dtype=float)
    t = np.arange(y.size, dtype=float)
    tt, yy = step_changes(t, y)
    if y.size == 0:
        assert tt.size == 0
        return
    # sample-and-hold of the change points gives back the signal
    idx = np.searchsorted(tt, t, side="right") - 1
    np.testing.assert_array_equal(yy[idx], y)
