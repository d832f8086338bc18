"""A running median by a multiplicative quantile tracker: scale-free, constant work per value.

``track_median(estimate, count, value)`` moves the estimate up by a relative step if the value
is above it, down otherwise; the step shrinks from 1/2 to ``MEDIAN_STEP`` as values arrive, so
the estimate settles within tens of values whatever their scale and then follows a drifting
median within about +-``MEDIAN_STEP`` per value. It starts at the first nonzero value (a
multiplicative tracker cannot leave 0). Used on ``|dI|``, the current's sample-to-sample
change, by ``ours`` (its noise) and :class:`~rimless.signal.RippleCanceller` (its clipping and
significance): ``MAD_TO_SIGMA x`` the median of ``|x|`` is the standard deviation of a Gaussian
``x`` (of a difference of two samples: divide by ``sqrt 2`` for one sample's).
"""

from __future__ import annotations

__all__ = ["MAD_TO_SIGMA", "MEDIAN_STEP", "track_median"]

MEDIAN_STEP = 0.02
"""Relative step of the converged tracker (+-2 % per value)."""
MAD_TO_SIGMA = 1.4826
"""The standard deviation of a zero-mean Gaussian over the median of its absolute value."""


def track_median(estimate: float, count: float, value: float) -> tuple[float, float]:
    """One value into the tracker: the new ``(estimate, count)``.

    ``estimate <= 0`` is the state before any value (``count`` 0); it stays there until a
    nonzero value arrives, which becomes the first estimate (moved by the first step).
    """
    start = value if estimate <= 0.0 else estimate
    step = max(MEDIAN_STEP, 1.0 / (2.0 + count))
    moved = start * (1.0 + step * (1.0 if value > start else -1.0))
    if moved > 0.0:
        return moved, count + 1.0
    return estimate, count
