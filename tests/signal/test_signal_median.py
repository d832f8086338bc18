"""The running-median tracker: known answers, scale-free, its start."""

from __future__ import annotations

import numpy as np
import pytest

from rimless.signal import MEDIAN_STEP, track_median


def _run(values: np.ndarray) -> tuple[float, float]:
    estimate, count = 0.0, 0.0
    for v in values.tolist():
        estimate, count = track_median(estimate, count, v)
    return estimate, count


def test_settles_at_the_median() -> None:
    x = np.abs(np.random.default_rng(0).normal(0.0, 2.0, 5000))
    estimate, count = _run(x)
    assert count == x.size
    assert estimate == pytest.approx(np.median(x), rel=3 * MEDIAN_STEP)


def test_is_scale_free() -> None:
    x = np.abs(np.random.default_rng(1).standard_normal(500))
    a, _ = _run(x)
    b, _ = _run(1024.0 * x)  # a power of two: the arithmetic scales exactly
    assert b == 1024.0 * a


def test_starts_at_the_first_nonzero_value() -> None:
    assert track_median(0.0, 0.0, 0.0) == (0.0, 0.0)
    # the first value, moved by the first step (1/2): down, as it is not above itself
    assert track_median(0.0, 0.0, 0.4) == pytest.approx((0.2, 1.0))
    assert track_median(0.2, 1.0, 1.0) == pytest.approx((0.2 * (1 + 1 / 3), 2.0))
