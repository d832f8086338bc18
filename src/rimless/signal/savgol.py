"""Offline (centred) Savitzky-Golay smoothing and differentiation, through :mod:`scipy.signal`.

The thesis filters the motor current with a Savitzky-Golay filter of polynomial order 4 and a
window of 51 samples (sect. 4.3.2). A centred window uses (window - 1) / 2 future samples, so an
online decision made from it lags by that many samples: 25 samples = 250 ms at 100 Hz, not the
25 ms printed in sect. 6.1 (ERRATA 9). :func:`savgol_delay_samples` returns that lag.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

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
    "savgol_smooth_blocks",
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


def _centred_input(
    x: ArrayLike, *, window: int, order: int, derivs: Sequence[int], delta_s: float
) -> FloatArray:
    # the checked arguments of a centred filter and its input as float64 with a time axis
    for d in derivs:
        _check(window, order, d, delta_s)
    if window % 2 == 0:
        raise ValueError(f"a centred window must be odd, got {window}")
    values = np.asarray(x, dtype=np.float64)
    if values.ndim == 0:
        raise ValueError("x must have a time axis")
    return values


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
    values = _centred_input(x, window=window, order=order, derivs=(deriv,), delta_s=delta_s)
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


def _direct(x: FloatArray, window: int, order: int, deriv: int, delta_s: float) -> FloatArray:
    out = savgol_filter(x, window, order, deriv=deriv, delta=delta_s, axis=0, mode="interp")
    return np.asarray(out, dtype=np.float64)


_FFT_LENGTH = 4096  # overlap-save block length (fastest of 1024-8192 on the reference machine)
_FFT_GROUP_VALUES = 1 << 16  # samples (all channels) transformed at once: the group's input,
# spectrum and outputs (~1 MiB each at 64 Ki values) stay in the second-level cache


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
    for the thesis's window of 51. The outputs of :func:`savgol_smooth_blocks`, assembled.
    """
    values = np.asarray(x, dtype=np.float64)
    outs: list[FloatArray] | None = None
    for lo, hi, ys in savgol_smooth_blocks(
        values, derivs=derivs, window=window, order=order, delta_s=delta_s
    ):
        if outs is None:
            outs = [np.empty(values.shape, dtype=np.float64) for _ in derivs]
        for out, y in zip(outs, ys, strict=True):
            out[lo:hi] = y
    if outs is None:  # no rows
        return tuple(values.copy() for _ in derivs)
    return tuple(outs)


def savgol_smooth_blocks(
    x: ArrayLike,
    *,
    derivs: Sequence[int],
    window: int = DEFAULT_WINDOW,
    order: int = DEFAULT_ORDER,
    delta_s: float = DEFAULT_DELTA_S,
    part: int = 0,
    parts: int = 1,
) -> Iterator[tuple[int, int, tuple[FloatArray, ...]]]:
    """:func:`savgol_smooth_many` one block of rows at a time: ``(start, stop, outputs)``.

    The blocks cover the rows of ``x`` once each (in no promised order); ``outputs`` holds,
    per ``deriv``, rows ``start:stop`` of :func:`savgol_smooth_many`'s result, bit for bit,
    as arrays that are valid until the next block is drawn (they may be reused). So a caller
    that consumes the filtered signal block by block (e.g. a model evaluated on it) never
    holds it whole. Interior blocks are the overlap-save blocks: transformed a few at a time
    straight from ``x`` (only a group that runs past the end is copied and zero-padded), so
    the working set is a fixed few MiB whatever the length, and smaller for a short signal.

    ``part`` of ``parts`` (``0 <= part < parts``) yields only that share of the blocks: the
    shares of ``part = 0 .. parts - 1`` are disjoint and together cover the rows once, with
    the same values, so threads can filter one signal in parallel (numpy and scipy's FFT
    release the GIL), each drawing its own share.
    """
    if not 0 <= part < parts:
        raise ValueError(f"part must be in [0, parts), got part={part}, parts={parts}")
    values = _centred_input(x, window=window, order=order, derivs=derivs, delta_s=delta_s)
    n = values.shape[0]
    if n == 0:
        return
    if n < 2 * window or window < 3:
        if part != 0:
            return
        yield (
            0,
            n,
            tuple(
                savgol_smooth(values, window=window, order=order, deriv=d, delta_s=delta_s)
                for d in derivs
            ),
        )
        return
    half = (window - 1) // 2
    # the ends: the polynomial of the first or last full window (savgol_smooth's values)
    head, tail = values[:window], values[n - window :]
    if part == 0:
        for lo, rows, kept in ((0, head, slice(None, half)), (n - half, tail, slice(-half, None))):
            yield (
                lo,
                lo + half,
                tuple(_direct(rows, window, order, d, delta_s)[kept] for d in derivs),
            )
    nfft = max(_FFT_LENGTH, 2 * window)
    step = nfft - window + 1  # outputs per block
    channels = values.shape[1:]
    width = int(np.prod(channels, dtype=np.int64))
    lead = (-1,) + (1,) * len(channels)
    # each filter's spectrum repeated along the channels: a product over whole contiguous
    # rows (broadcasting it along a short last axis makes numpy loop over that axis alone)
    spectra = [
        np.ascontiguousarray(
            np.broadcast_to(
                sp_fft.rfft(
                    savgol_coeffs(window, order, deriv=d, delta=delta_s, use="dot")[::-1], nfft
                ).reshape(lead),
                (nfft // 2 + 1, *channels),
            )
        )
        for d in derivs
    ]
    blocks = -(-(n - window + 1) // step)  # block k reads rows k step .. k step + nfft - 1
    inside = max(0, (n - nfft) // step + 1)  # blocks that end within x
    group = max(1, _FFT_GROUP_VALUES // (nfft * max(width, 1)))
    product: np.ndarray | None = None
    # this part's share: a contiguous run of the groups
    starts = range(0, blocks, group)
    share = -(-len(starts) // parts)
    for g0 in starts[part * share : (part + 1) * share]:
        g1 = min(blocks, g0 + group)
        if g1 <= inside:
            src, first = values, g0 * step
        else:  # the group reaches past the end: a zero-padded copy of its rows
            src = np.zeros(((g1 - g0) * step + window - 1, *channels))
            src[: n - g0 * step] = values[g0 * step :]
            first = 0
        seg = np.lib.stride_tricks.as_strided(
            src[first:],
            shape=(g1 - g0, nfft, *channels),
            strides=(step * src.strides[0], *src.strides),
            writeable=False,
        )
        spectrum = sp_fft.rfft(seg, axis=1)
        ys = []
        for k, h in enumerate(spectra):
            if k == len(spectra) - 1:
                product = np.multiply(spectrum, h, out=spectrum)
            else:
                if product is None or product.shape != spectrum.shape:
                    product = np.empty_like(spectrum)
                np.multiply(spectrum, h, out=product)
            ys.append(sp_fft.irfft(product, nfft, axis=1, overwrite_x=True)[:, window - 1 :])
        product = None if product is spectrum else product
        for b in range(g1 - g0):
            lo = (g0 + b) * step + half
            hi = min(lo + step, n - half)
            yield lo, hi, tuple(y[b, : hi - lo] for y in ys)
