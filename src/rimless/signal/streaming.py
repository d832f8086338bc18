"""Streaming Savitzky-Golay filter with explicit state: chunked input gives the whole-input output.

One :class:`StreamingSavgol` per filter (and per group of channels: a 2-D chunk, time along
axis 0, filters every column at once, e.g. six motors). ``process(chunk)`` returns one output
per input sample; the state between calls is the last ``window - 1`` input samples and the
number of samples seen (:class:`SavgolState`), like the ``zi`` of ``scipy.signal.lfilter``.

Each output is a fixed dot product of the trailing window with Savitzky-Golay coefficients from
``scipy.signal.savgol_coeffs`` (``use="dot"``), computed as a sum over the taps in a fixed order
over the whole chunk at once. The arithmetic for a sample does not depend on how the input was
cut into chunks, so feeding a signal in any chunking gives bit-for-bit the same output as
feeding it whole. Work per sample is constant (``window`` multiply-adds per channel).

Two evaluation points (``evaluate_at``):

``"newest"`` (causal)
    the polynomial fitted over the trailing window is evaluated at the newest sample:
    ``savgol_coeffs(window, order, pos=window - 1)``. No lag (``delay_samples == 0``): output
    ``k`` estimates input ``k`` from samples ``k - window + 1 .. k``; it is noisier than the
    centred estimate and rings more at steps.
``"centre"`` (centred, delayed)
    the same trailing window evaluated at its centre: output ``k`` estimates input
    ``k - (window - 1) // 2`` and equals the offline centred filter
    (:func:`~rimless.signal.savgol_smooth`) delayed by ``delay_samples = (window - 1) // 2``
    samples, from sample ``window - 1`` on. 25 samples = 250 ms for the thesis's window of 51
    at 100 Hz (ERRATA 9).

Warm-up (the first ``window - 1`` samples, before the window is full): output ``k`` is the
least-squares fit of degree ``min(order, k)`` over the ``k + 1`` samples seen so far, evaluated
at sample ``k`` (newest) or at sample ``max(k - delay_samples, 0)`` (centre; before sample
``delay_samples`` there is no input that old yet, and the fit is evaluated at sample 0). The
warm-up is exact for polynomials of degree up to ``min(order, k)``; the first output of the
smoothing filter is the first input itself, the first output of a derivative filter is 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from scipy.signal import savgol_coeffs

from rimless._typing import ArrayLike, FloatArray
from rimless.signal.savgol import (
    DEFAULT_DELTA_S,
    DEFAULT_ORDER,
    DEFAULT_WINDOW,
    _check,
    savgol_delay_samples,
)

__all__ = ["EvaluateAt", "SavgolState", "StreamingSavgol"]

EvaluateAt = Literal["newest", "centre"]


@dataclass(frozen=True, slots=True)
class SavgolState:
    """The state of a :class:`StreamingSavgol` between two chunks.

    Attributes:
        n_seen: input samples processed since the start (or the last reset).
        history: the last ``min(n_seen, window - 1)`` input samples, time along axis 0, float64;
            ``None`` before the first chunk (the channel shape is not known yet).
    """

    n_seen: int = 0
    history: FloatArray | None = None


class StreamingSavgol:
    """Savitzky-Golay smoothing or derivative over a trailing window, chunk by chunk.

    Args:
        window: window length, samples (thesis: 51). Any length >= 1 for ``"newest"``; odd for
            ``"centre"``.
        order: polynomial degree, < window (thesis: 4).
        deriv: derivative order (0: smoothing), per second.
        delta_s: sample spacing, s.
        evaluate_at: ``"newest"`` (causal, no lag) or ``"centre"`` (lags by
            ``(window - 1) // 2`` samples); see the module docstring.

    Feeding ``x[:7]`` then ``x[7:]`` returns, concatenated, exactly ``process(x)`` after a
    :meth:`reset`.
    """

    def __init__(
        self,
        *,
        window: int = DEFAULT_WINDOW,
        order: int = DEFAULT_ORDER,
        deriv: int = 0,
        delta_s: float = DEFAULT_DELTA_S,
        evaluate_at: EvaluateAt = "newest",
    ) -> None:
        _check(window, order, deriv, delta_s)
        if evaluate_at not in ("newest", "centre"):
            raise ValueError(f"evaluate_at must be 'newest' or 'centre', got {evaluate_at!r}")
        if evaluate_at == "centre" and window % 2 == 0:
            raise ValueError(f"a centred window must be odd, got {window}")
        self.window = window
        self.order = order
        self.deriv = deriv
        self.delta_s = float(delta_s)
        self.evaluate_at: EvaluateAt = evaluate_at
        self.delay_samples = savgol_delay_samples(window, causal=evaluate_at == "newest")
        pos = window - 1 if evaluate_at == "newest" else self.delay_samples
        self.coefficients: FloatArray = self._coeffs(window, order, pos)
        """Dot-product coefficients over the trailing window, oldest sample first."""
        self._warmup = [
            self._coeffs(n, min(order, n - 1), self._warmup_pos(n)) for n in range(1, window)
        ]
        self._state = SavgolState()

    def _warmup_pos(self, n: int) -> int:
        if self.evaluate_at == "newest":
            return n - 1
        return max(n - 1 - self.delay_samples, 0)

    def _coeffs(self, n: int, order: int, pos: int) -> FloatArray:
        c = savgol_coeffs(n, order, deriv=self.deriv, delta=self.delta_s, pos=pos, use="dot")
        return np.asarray(c, dtype=np.float64)

    @property
    def state(self) -> SavgolState:
        """The current state (a snapshot; pass it to :meth:`restore` to resume from it)."""
        s = self._state
        history = None if s.history is None else s.history.copy()
        return SavgolState(n_seen=s.n_seen, history=history)

    def restore(self, state: SavgolState) -> None:
        """Continue from a state taken from :attr:`state` of a filter with the same settings."""
        keep = min(state.n_seen, self.window - 1)
        if state.history is not None and state.history.shape[0] != keep:
            raise ValueError(f"state history has {state.history.shape[0]} samples, expected {keep}")
        if state.history is None and state.n_seen:
            raise ValueError("state with samples seen but no history")
        history = None if state.history is None else np.array(state.history, dtype=np.float64)
        self._state = SavgolState(n_seen=int(state.n_seen), history=history)

    def reset(self) -> None:
        """Forget every sample seen (the next chunk starts a new warm-up)."""
        self._state = SavgolState()

    def process(self, chunk: ArrayLike) -> FloatArray:
        """Filter the next samples; returns one output per input sample (same shape)."""
        x = np.asarray(chunk, dtype=np.float64)
        if x.ndim == 0:
            raise ValueError("chunk must have a time axis (axis 0)")
        history = self._state.history
        if history is None:
            history = np.empty((0, *x.shape[1:]), dtype=np.float64)
        elif history.shape[1:] != x.shape[1:]:
            raise ValueError(
                f"chunk has channel shape {x.shape[1:]}, the filter was started with "
                f"{history.shape[1:]}"
            )
        m = x.shape[0]
        n_seen = self._state.n_seen
        w = self.window
        out = np.empty_like(x)
        ext = np.concatenate([history, x], axis=0)
        offset = n_seen - history.shape[0]  # global index of ext[0]
        # Warm-up: the first window - 1 samples of the stream (offset == 0 here).
        n_warm = min(max(w - 1 - n_seen, 0), m)
        for i in range(n_warm):
            k = n_seen + i
            out[i] = np.tensordot(self._warmup[k], ext[: k + 1], axes=(0, 0))
        # Full windows: a fixed-order sum over the taps, vectorised over the chunk.
        count = m - n_warm
        if count:
            start = n_seen + n_warm - w + 1 - offset
            c = self.coefficients
            # written in place into the output (the same products and sums, in the same order)
            acc = np.multiply(c[0], ext[start : start + count], out=out[n_warm:])
            term = np.empty_like(acc)
            for j in range(1, w):
                acc += np.multiply(c[j], ext[start + j : start + j + count], out=term)
        keep = min(n_seen + m, w - 1)
        new_history = ext[ext.shape[0] - keep :].copy()
        self._state = SavgolState(n_seen=n_seen + m, history=new_history)
        return out
