"""Labels on another time base (e.g. video frames at 60 fps) brought onto the sample times."""

from __future__ import annotations

import numpy as np

from rimless._typing import ArrayLike, UInt8Array

__all__ = ["align_labels"]


def align_labels(
    label_time_s: ArrayLike, labels: ArrayLike, target_time_s: ArrayLike
) -> UInt8Array:
    """Sample-and-hold of the latest label at or before each target time.

    Target sample ``k`` gets ``labels[j]`` for the largest ``j`` with ``label_time_s[j] <=
    target_time_s[k]``; target times before the first label get the first label. This is the
    causal counterpart of the thesis's interpolation of 60 fps video labels onto the 100 Hz
    samples (sect. 3.5): a label holds from its frame until the next frame.

    Args:
        label_time_s: times of the labels, s, non-decreasing.
        labels: 0/1 labels, one per label time.
        target_time_s: sample times, s.

    Returns:
        uint8 labels, one per target time.
    """
    lt = np.asarray(label_time_s, dtype=np.float64)
    lab = np.asarray(labels)
    tt = np.asarray(target_time_s, dtype=np.float64)
    if lt.ndim != 1 or lab.shape != lt.shape:
        raise ValueError(f"label times {lt.shape} and labels {lab.shape} must be equal 1-D")
    if lt.size == 0:
        raise ValueError("no labels")
    if np.any(np.diff(lt) < 0):
        raise ValueError("label times must be non-decreasing")
    idx = np.searchsorted(lt, tt, side="right") - 1
    idx = np.clip(idx, 0, lt.size - 1)
    return np.asarray(lab[idx] != 0, dtype=np.uint8)
