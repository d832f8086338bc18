"""The ground truth's own gait-phase map: contact as a function of the spoke angle alone.

On a periodic gait a wheel touches down and lifts off at stable encoder angles modulo the
spoke period (``rimless.detect.phasemap`` learns that map from the current). Given the ground
truth, the same map is known in hindsight: each bin's contact fraction over the recording. Its
labels (the fraction thresholded at 1/2) are the best any detector that decides from the angle
alone can do on that recording, knowing the answer: an upper bound for a learnt map
(``benchmarks/ceiling.py``, ``benchmarks/devloop.py truthmap``).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from rimless._typing import BoolArray, FloatArray, IntArray
from rimless.errors import RimlessError

__all__ = ["TRUTH_MAP_BINS", "truth_phase_labels", "truth_phase_map"]

TRUTH_MAP_BINS = 96
"""Bins of the spoke period (as many as the gait-phase map of ``ours``)."""


def truth_phase_map(
    position_rad: npt.ArrayLike,
    truth: npt.ArrayLike,
    observable: npt.ArrayLike,
    *,
    spoke_count: int,
    bins: int = TRUTH_MAP_BINS,
) -> tuple[IntArray, FloatArray]:
    """Each sample's bin of the spoke period and the truth's contact fraction per bin.

    ``position_rad`` is the encoder angle, rad (any reference: the map is per recording),
    ``truth`` the ground-truth contact per sample and ``observable`` the samples that count;
    the spoke period is ``2 pi / spoke_count``. A bin no observable sample falls in has the
    fraction 0.
    """
    if spoke_count < 1 or bins < 1:
        raise RimlessError(
            f"truth_phase_map: spoke_count and bins must be >= 1, got {spoke_count}, {bins}"
        )
    pos = np.asarray(position_rad, dtype=np.float64)
    hit = np.asarray(truth, dtype=bool)
    obs = np.asarray(observable, dtype=bool)
    if not pos.shape == hit.shape == obs.shape or pos.ndim != 1:
        raise RimlessError("truth_phase_map: position, truth and observable must be 1-D, alike")
    period = 2.0 * math.pi / spoke_count
    index = np.floor(np.mod(pos, period) / period * bins).astype(np.int64)
    index = np.minimum(index, bins - 1)  # (mod can round up to the period itself)
    counts = np.bincount(index[obs], minlength=bins)
    hits = np.bincount(index[obs], weights=hit[obs].astype(np.float64), minlength=bins)
    fraction: FloatArray = hits / np.maximum(counts, 1)
    return index, fraction


def truth_phase_labels(
    position_rad: npt.ArrayLike,
    truth: npt.ArrayLike,
    observable: npt.ArrayLike,
    *,
    spoke_count: int,
    bins: int = TRUTH_MAP_BINS,
) -> BoolArray:
    """Per sample, the truth's gait-phase map's label at its angle (:func:`truth_phase_map`,
    contact where the bin's contact fraction is at least 1/2)."""
    index, fraction = truth_phase_map(
        position_rad, truth, observable, spoke_count=spoke_count, bins=bins
    )
    labels: BoolArray = fraction[index] >= 0.5
    return labels
