"""The FFT form of the centred Savitzky-Golay filter against scipy's direct one."""

from __future__ import annotations

import numpy as np
import pytest

from rimless.signal import savgol_smooth, savgol_smooth_many


@pytest.mark.parametrize("n", [30, 101, 102, 5000, 9001])
def test_matches_direct_filter_edges_exactly(n: int) -> None:
    x = np.random.default_rng(n).standard_normal((n, 3))
    smooth, deriv = savgol_smooth_many(x, derivs=(0, 1), delta_s=0.01)
    want0 = savgol_smooth(x, delta_s=0.01)
    want1 = savgol_smooth(x, deriv=1, delta_s=0.01)
    np.testing.assert_array_equal(smooth[:25], want0[:25])
    np.testing.assert_array_equal(smooth[-25:], want0[-25:])
    np.testing.assert_array_equal(deriv[-25:], want1[-25:])
    np.testing.assert_allclose(smooth, want0, rtol=0, atol=1e-13)
    np.testing.assert_allclose(deriv, want1, rtol=0, atol=1e-10)


def test_polynomials_up_to_the_order_are_exact() -> None:
    t = np.arange(6000) * 0.01
    x = 0.3 * t**4 - t**3 + 2.0 * t - 1.0
    smooth, deriv = savgol_smooth_many(x, derivs=(0, 1), delta_s=0.01)
    scale = np.abs(x).max()
    np.testing.assert_allclose(smooth, x, rtol=0, atol=1e-10 * scale)  # as scipy's direct filter
    np.testing.assert_allclose(deriv, 1.2 * t**3 - 3 * t**2 + 2.0, rtol=0, atol=1e-9 * scale)


def test_one_dimensional_and_bad_window() -> None:
    x = np.random.default_rng(1).standard_normal(700)
    (y,) = savgol_smooth_many(x, derivs=(0,))
    assert y.shape == x.shape
    with pytest.raises(ValueError, match="odd"):
        savgol_smooth_many(x, derivs=(0,), window=50)
