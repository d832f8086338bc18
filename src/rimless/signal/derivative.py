"""Angular acceleration from sampled angular velocity.

The thesis derives the wheel acceleration by a forward finite difference (eq. 4.1); a
Savitzky-Golay first derivative of the velocity is the smoother alternative.
"""

from __future__ import annotations

import numpy as np

from rimless._typing import ArrayLike, FloatArray
from rimless.signal.savgol import DEFAULT_DELTA_S, DEFAULT_ORDER, DEFAULT_WINDOW, savgol_smooth

__all__ = [
    "FINITE_DIFFERENCE_DELAY_SAMPLES",
    "finite_difference_acceleration",
    "savgol_acceleration",
]

FINITE_DIFFERENCE_DELAY_SAMPLES = 1
"""The forward difference at sample i needs sample i + 1: online it lags by one sample."""


def finite_difference_acceleration(velocity: ArrayLike, *, dt_s: float) -> FloatArray:
    """Forward-difference acceleration, thesis eq. (4.1).

    ``Δα_W(t_i) = ω_W(t_{i+1}) - ω_W(t_i)`` and ``α_W(t_i) = Δα_W(t_i) / Δt``. The last sample
    has no successor: it repeats the previous difference (a backward difference there); a
    single sample gives 0. Time along axis 0; 2-D arrays differentiate every column.

    Args:
        velocity: angular velocity, rad/s.
        dt_s: sample spacing Δt, s (thesis: 0.01 s at 100 Hz).

    Returns:
        angular acceleration, rad/s², same shape as ``velocity``.
    """
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise ValueError(f"dt_s must be a positive number, got {dt_s}")
    w = np.asarray(velocity, dtype=np.float64)
    if w.ndim == 0:
        raise ValueError("velocity must have a time axis")
    out = np.zeros_like(w)
    if w.shape[0] < 2:
        return out
    out[:-1] = np.diff(w, axis=0) / dt_s
    out[-1] = out[-2]
    return out


def savgol_acceleration(
    velocity: ArrayLike,
    *,
    window: int = DEFAULT_WINDOW,
    order: int = DEFAULT_ORDER,
    delta_s: float = DEFAULT_DELTA_S,
) -> FloatArray:
    """Centred Savitzky-Golay first derivative of the velocity, rad/s² (offline).

    Exact for velocities that are polynomials of degree up to ``order``; lags an online
    decision by ``(window - 1) // 2`` samples. For a causal estimate use
    ``StreamingSavgol(deriv=1, evaluate_at="newest")`` on the velocity.
    """
    return savgol_smooth(velocity, window=window, order=order, deriv=1, delta_s=delta_s)
