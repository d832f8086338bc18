"""Offline Savitzky-Golay smoothing and the delays: exact on polynomials up to the order."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rimless.signal import (
    effective_window,
    finite_difference_acceleration,
    savgol_acceleration,
    savgol_delay_samples,
    savgol_smooth,
)


def _poly(coeffs: list[float], t: np.ndarray, deriv: int = 0) -> np.ndarray:
    p = np.polynomial.Polynomial(coeffs)
    return np.asarray(p.deriv(deriv)(t) if deriv else p(t), dtype=np.float64)


@pytest.mark.parametrize("degree", [0, 1, 2, 3, 4])
@pytest.mark.parametrize("deriv", [0, 1, 2])
def test_offline_exact_on_polynomials(degree: int, deriv: int) -> None:
    dt = 0.01
    t = np.arange(300) * dt
    coeffs = [0.3, -1.2, 2.5, -0.7, 0.4][: degree + 1]
    x = _poly(coeffs, t)
    y = savgol_smooth(x, window=51, order=4, deriv=deriv, delta_s=dt)
    np.testing.assert_allclose(y, _poly(coeffs, t, deriv), rtol=1e-8, atol=1e-8)


def test_offline_multichannel_matches_columns() -> None:
    rng = np.random.default_rng(1)
    x = rng.normal(size=(200, 6))
    y = savgol_smooth(x, window=21, order=3)
    for j in range(6):
        np.testing.assert_allclose(y[:, j], savgol_smooth(x[:, j], window=21, order=3), atol=1e-12)


def test_offline_short_signal_uses_shorter_window() -> None:
    t = np.arange(10) * 0.01
    x = 2.0 + 3.0 * t
    assert effective_window(10, window=51, order=4) == (9, 4)
    assert effective_window(3, window=51, order=4) == (3, 2)
    assert effective_window(1, window=51, order=4) == (1, 0)
    np.testing.assert_allclose(savgol_smooth(x), x, atol=1e-12)
    np.testing.assert_allclose(savgol_smooth(x, deriv=1), np.full(10, 3.0), atol=1e-9)
    assert savgol_smooth(np.empty(0)).shape == (0,)


def test_offline_reduces_noise() -> None:
    rng = np.random.default_rng(2)
    t = np.arange(2000) * 0.01
    clean = np.sin(2 * math.pi * 0.5 * t)
    noisy = clean + rng.normal(scale=0.2, size=t.size)
    err = np.std(savgol_smooth(noisy) - clean)
    assert err < 0.2 / 3


def test_delay_samples() -> None:
    assert savgol_delay_samples(51, causal=False) == 25
    assert savgol_delay_samples(51, causal=True) == 0
    # ERRATA 9: at 100 Hz the centred window of 51 delays a decision by 250 ms, not 25 ms.
    assert savgol_delay_samples(51, causal=False) / 100.0 == pytest.approx(0.25)


def test_bad_options() -> None:
    with pytest.raises(ValueError, match="odd"):
        savgol_smooth(np.zeros(100), window=50)
    with pytest.raises(ValueError, match="order"):
        savgol_smooth(np.zeros(100), window=5, order=5)
    with pytest.raises(ValueError, match="delta_s"):
        savgol_smooth(np.zeros(100), delta_s=0.0)


def test_finite_difference_is_eq_4_1() -> None:
    dt = 0.01
    w = np.array([0.0, 1.0, 3.0, 6.0])
    a = finite_difference_acceleration(w, dt_s=dt)
    np.testing.assert_allclose(a, [100.0, 200.0, 300.0, 300.0])
    assert finite_difference_acceleration(np.array([5.0]), dt_s=dt).tolist() == [0.0]
    two = finite_difference_acceleration(np.stack([w, 2 * w], axis=1), dt_s=dt)
    np.testing.assert_allclose(two[:, 1], 2 * a)


def test_finite_difference_exact_on_linear_velocity() -> None:
    t = np.arange(50) * 0.01
    np.testing.assert_allclose(
        finite_difference_acceleration(1.0 + 4.0 * t, dt_s=0.01), np.full(50, 4.0)
    )


def test_savgol_acceleration_exact_on_quartic_velocity() -> None:
    t = np.arange(200) * 0.01
    coeffs = [0.1, 0.5, -2.0, 1.0, 0.3]
    a = savgol_acceleration(_poly(coeffs, t))
    np.testing.assert_allclose(a, _poly(coeffs, t, 1), rtol=1e-8, atol=1e-8)
