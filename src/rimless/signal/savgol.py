"""Offline (centred) Savitzky-Golay smoothing and differentiation, through :mod:`scipy.signal`.

The thesis filters the motor current with a Savitzky-Golay filter of polynomial order 4 and a
window of 51 samples (sect. 4.3.2). A centred window uses (window - 1) / 2 future samples, so an
online decision made from it lags by that many samples: 25 samples = 250 ms at 100 Hz, not the
25 ms printed in sect. 6.1 (ERRATA 9). :func:`savgol_delay_samples` returns that lag.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy import fft as sp_fft
from scipy.signal import savgol_coeffs, savgol_filter

from rimless._typing import ArrayLike, FloatArray

__all__ = [
    "DEFAULT_DELTA_S",
    "DEFAULT_ORDER",
    "DEFAULT_WINDOW",
    "effective_window",
    "savgol_delay_samples",
    "savgol_smooth",
    "savgol_smooth_many",
]

DEFAULT_WINDOW = 51
"""Window length, samples (thesis sect. 4.3.2)."""
DEFAULT_ORDER = 4
"""Polynomial order (thesis sect. 4.3.2)."""
DEFAULT_DELTA_S = 0.01
"""Sample spacing, s: the SCOUT motion controller logs at 100 Hz (thesis sect. 4.1.2, [Ave20])."""


def _check(window: int, order: int, deriv: int, delta_s: float) -> None:
    if window < 1:
        raise ValueError(f"window must be at least 1, got {window}")
    if not 0 <= order < window:
        raise ValueError(f"order must be in [0, window), got order={order}, window={window}")
    if deriv < 0:
        raise ValueError(f"deriv must be >= 0, got {deriv}")
    if not (np.isfinite(delta_s) and delta_s > 0):
        raise ValueError(f"delta_s must be a positive number, got {delta_s}")


def effective_window(n_samples: int, *, window: int, order: int) -> tuple[int, int]:
    """The (window, order) :func:`savgol_smooth` uses for a signal of ``n_samples``.

    A signal shorter than the window is filtered with the longest odd window that fits and the
    order lowered to at most window - 1, so short segments are smoothed rather than refused.
    """
    if n_samples >= window:
        return window, order
    w = n_samples if n_samples % 2 else n_samples - 1
    w = max(w, 1)
    return w, min(order, w - 1)


def savgol_smooth(
    x: ArrayLike,
    *,
    window: int = DEFAULT_WINDOW,
    order: int = DEFAULT_ORDER,
    deriv: int = 0,
    delta_s: float = DEFAULT_DELTA_S,
) -> FloatArray:
    """Centred (offline) Savitzky-Golay smoothing or derivative along axis 0 (time).

    Each output sample is the value (``deriv=0``) or the ``deriv``-th time derivative of the
    least-squares polynomial of degree ``order`` fitted over the ``window`` samples centred on
    it; the first and last (window - 1) / 2 samples use the polynomial fitted to the first or
    last full window (``scipy.signal.savgol_filter(..., mode="interp")``). The result is exact
    for polynomials of degree up to ``order``. It uses future samples: as an online decision it
    lags by :func:`savgol_delay_samples` ``(window, causal=False)`` samples.

    Args:
        x: samples, time along axis 0; a 2-D array filters every column (e.g. six motors).
        window: window length, samples, odd (thesis: 51). Shorter signals: see
            :func:`effective_window`.
        order: polynomial degree (thesis: 4).
        deriv: derivative order (0: smoothing, 1: first derivative, ...), per second.
        delta_s: sample spacing, s.

    Returns:
        float64 array of ``x``'s shape.
    """
    _check(window, order, deriv, delta_s)
    if window % 2 == 0:
        raise ValueError(f"a centred window must be odd, got {window}")
    values = np.asarray(x, dtype=np.float64)
    if values.ndim == 0:
        raise ValueError("x must have a time axis")
    n = values.shape[0]
    if n == 0:
        return values.copy()
    w, p = effective_window(n, window=window, order=order)
    out = savgol_filter(values, w, p, deriv=deriv, delta=delta_s, axis=0, mode="interp")
    return np.asarray(out, dtype=np.float64)


def savgol_delay_samples(window: int, *, causal: bool) -> int:
    """Samples by which an online decision based on the filter output lags the input.

    ``causal=True``: the fit is evaluated at the newest sample of the trailing window
    (:class:`~rimless.signal.StreamingSavgol` with ``evaluate_at="newest"``): no lag, 0.
    ``causal=False``: the centred fit needs (window - 1) // 2 future samples, so the estimate
    for sample k is known only when sample k + (window - 1) // 2 arrives: 25 samples (250 ms at
    100 Hz) for the thesis's window of 51 (ERRATA 9; the thesis prints 25 ms).
    """
    if window < 1:
        raise ValueError(f"window must be at least 1, got {window}")
    return 0 if causal else (window - 1) // 2


_FFT_LENGTH = 4096  # overlap-save block length (fastest of 1024-8192 on the reference machine)
_FFT_GROUP = 64  # blocks transformed at once (a few MiB: stays in cache)


def savgol_smooth_many(
    x: ArrayLike,
    *,
    derivs: Sequence[int],
    window: int = DEFAULT_WINDOW,
    order: int = DEFAULT_ORDER,
    delta_s: float = DEFAULT_DELTA_S,
) -> tuple[FloatArray, ...]:
    """:func:`savgol_smooth` of ``x`` for several derivative orders at once, by FFT.

    One overlap-save FFT of ``x`` serves every ``deriv`` in ``derivs`` (e.g. ``(0, 1)``: the
    smoothed velocity and the acceleration). The ``(window - 1) // 2`` samples at each end are
    :func:`savgol_smooth`'s exactly (the polynomial of the first or last full window); the
    interior agrees with it to FFT rounding, about 1e-15 of the signal's magnitude per
    derivative (``delta_s ** -deriv`` times that for a derivative). Signals shorter than two
    windows are filtered directly. Several times faster than ``scipy.signal.savgol_filter``
    for the thesis's window of 51.
    """
    for d in derivs:
        _check(window, order, d, delta_s)
    if window % 2 == 0:
        raise ValueError(f"a centred window must be odd, got {window}")
    values = np.asarray(x, dtype=np.float64)
    if values.ndim == 0:
        raise ValueError("x must have a time axis")
    n = values.shape[0]
    if n < 2 * window or window < 3:
        return tuple(
            savgol_smooth(values, window=window, order=order, deriv=d, delta_s=delta_s)
            for d in derivs
        )
    half = (window - 1) // 2
    nfft = max(_FFT_LENGTH, 2 * window)
    step = nfft - window + 1  # outputs per block
    channels = values.shape[1:]
    lead = (-1,) + (1,) * len(channels)
    spectra = [
        sp_fft.rfft(
            savgol_coeffs(window, order, deriv=d, delta=delta_s, use="dot")[::-1], nfft
        ).reshape(lead)
        for d in derivs
    ]
    outs = [np.empty_like(values) for _ in derivs]
    blocks = -(-(n - window + 1) // step)
    padded = np.zeros((blocks * step + window - 1, *channels))
    padded[:n] = values
    stride0 = padded.strides[0]
    for g0 in range(0, blocks, _FFT_GROUP):
        g1 = min(blocks, g0 + _FFT_GROUP)
        seg = np.lib.stride_tricks.as_strided(
            padded[g0 * step :],
            shape=(g1 - g0, nfft, *channels),
            strides=(step * stride0, *padded.strides),
            writeable=False,
        )
        spectrum = sp_fft.rfft(seg, axis=1)
        lo, hi = g0 * step + half, min(g1 * step + half, n - half)
        for h, out in zip(spectra, outs, strict=True):
            y = sp_fft.irfft(spectrum * h, nfft, axis=1)[:, window - 1 :]
            out[lo:hi] = y.reshape(-1, *channels)[: hi - lo]
    for d, out in zip(derivs, outs, strict=True):
        kw = {"deriv": d, "delta": delta_s, "axis": 0, "mode": "interp"}
        out[:half] = savgol_filter(values[:window], window, order, **kw)[:half]
        out[n - half :] = savgol_filter(values[n - window :], window, order, **kw)[window - half :]
    return tuple(outs)
