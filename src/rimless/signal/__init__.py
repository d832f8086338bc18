"""Savitzky-Golay filtering, offline and streaming, acceleration from velocity, and the removal
of the motor current's ripple at the rotor's rotation frequency.

Depends only on numpy and scipy. See ``docs/signal.md`` for the filters, their delays and the
warm-up policy of the streaming form.
"""

from __future__ import annotations

from rimless.signal.derivative import (
    FINITE_DIFFERENCE_DELAY_SAMPLES,
    finite_difference_acceleration,
    savgol_acceleration,
)
from rimless.signal.median import MAD_TO_SIGMA, MEDIAN_STEP, track_median
from rimless.signal.ripple import RippleCanceller, RippleOutput, remove_ripple
from rimless.signal.savgol import (
    DEFAULT_DELTA_S,
    DEFAULT_ORDER,
    DEFAULT_WINDOW,
    effective_window,
    savgol_delay_samples,
    savgol_smooth,
    savgol_smooth_blocks,
    savgol_smooth_many,
)
from rimless.signal.streaming import EvaluateAt, SavgolState, StreamingSavgol

__all__ = [
    "DEFAULT_DELTA_S",
    "DEFAULT_ORDER",
    "DEFAULT_WINDOW",
    "FINITE_DIFFERENCE_DELAY_SAMPLES",
    "MAD_TO_SIGMA",
    "MEDIAN_STEP",
    "EvaluateAt",
    "RippleCanceller",
    "RippleOutput",
    "SavgolState",
    "StreamingSavgol",
    "effective_window",
    "finite_difference_acceleration",
    "remove_ripple",
    "savgol_acceleration",
    "savgol_delay_samples",
    "savgol_smooth",
    "savgol_smooth_blocks",
    "savgol_smooth_many",
    "track_median",
]
