"""One wheel's gait-phase template pooled with the other wheels' (the same gait, other angles).

On a periodic gait every wheel of the rover walks the same gait: its template (the
direction-normalised current per bin of the spoke angle, :mod:`rimless.detect.phasemap`) has
the shape of the others' up to a shift of the angle (each encoder counts from its own zero, and
a tripod's two groups are half a spoke period apart), a scale (each wheel carries its own load)
and an offset (each drive its own friction and sensor zero). Where a template is noisy (current
gain 0.1, a few visits per bin), the others' say where its edges are: each peer, aligned and
scaled to it, is a second measurement of the same bins, with the peer's own noise plus the
difference of the two wheels' gaits (a front wheel's stance is shorter than a middle one's).

:func:`pool_templates` aligns each peer by the circular cross-correlation of the two templates
(``scipy.fft``), scales it by least squares, and estimates the shape difference per bin as the
excess of the squared residual over the two noises, averaged over ``PEER_MISMATCH_FRACTION`` of
the period, plus the uncertainty of that average; it drops the bins where the peer contradicts
the template beyond ``PEER_CONSISTENCY_SIGMAS`` (an edge the wheels place differently), and
returns the precision-weighted mean of the template and its peers, bin by bin, with its standard
error. A peer *in phase* with the wheel (it visits the aligned bins at the same time, as on a
synchronous gait or within a tripod's group) shares the part of the template's error that comes
from the rover's own motion (the spread over visits beyond the sensor noise: a body that bounces
loads every such wheel alike), so that part is added to its variance: it averages away the
sensor noise only. A peer whose shape does not correlate with the template (a lifted wheel,
rough ground) is not used. Where the template is clean (current gain 1), its own precision
outweighs any peer and the edges stay its own.

Plain functions over arrays (numpy and scipy only); every constant is relative to the
templates' own noise or bin count.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy import fft
from scipy.ndimage import uniform_filter1d

__all__ = [
    "PEER_CONSISTENCY_SIGMAS",
    "PEER_MIN_CORRELATION",
    "PEER_MISMATCH_FRACTION",
    "PEER_PHASE_FRACTION",
    "align_peer",
    "pool_templates",
]

PEER_MIN_CORRELATION = 0.5
"""A peer is used when its aligned template correlates with the wheel's own by at least this
much (Pearson, over the bins): the same gait. A lifted wheel's flat template, or rough ground's
irregular stances, correlate less."""
PEER_MISMATCH_FRACTION = 1.0 / 6.0
"""The shape difference between a wheel's gait and a peer's is estimated over this fraction of
the spoke period around each bin (17 of 96 bins): long enough to average the noise, short enough
that an edge the two wheels place differently does not spread its difference over the whole
period. Benchmark driving cases, online, gain 1 / 0.1 (2026-12-24, development scripts, a
prototype without the consistency test and the in-phase rule): one difference for the whole
period 0.913 / 0.879, false touchdowns at gain 0.1 0.058; over 17 bins 0.917 / 0.878
(``docs/detection-log.md``, 2026-12-24, has every variant)."""
PEER_PHASE_FRACTION = 1.0 / 8.0
"""A peer is in phase with the wheel when its alignment shift is within this fraction of the
spoke period of the shift at which the two wheels visit the same bins at the same time (their
current bins' difference). Synchronous wheels align within a bin or two; a tripod's other group
is half a period away. 1/16 and 1/4 gave the same figures (``docs/detection-log.md``,
2026-12-24)."""
PEER_CONSISTENCY_SIGMAS = 3.0
"""A peer bin further from the wheel's own than this many standard deviations of the two
noises is not used (an edge the two wheels place differently, a misaligned impact peak)."""


def _mismatch_window(bins: int) -> int:
    # odd, at least 3 bins
    return max(2 * round(PEER_MISMATCH_FRACTION * bins / 2.0) + 1, 3)


def align_peer(own: np.ndarray, peer: np.ndarray) -> tuple[int, float, float]:
    """The circular shift, scale and correlation that best map ``peer`` onto ``own``.

    ``np.roll(peer, shift)`` maximises the circular cross-correlation of the two templates
    less their means; ``scale`` is the least-squares factor of the shifted peer's deviation
    from its mean onto ``own``'s; ``correlation`` is Pearson's over the bins at that shift
    (0 when either template is constant).
    """
    shifts, scales, correlations = _align(own, peer[np.newaxis, :])
    return int(shifts[0]), float(scales[0]), float(correlations[0])


def _align(own: np.ndarray, peers: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    # align_peer for every row of `peers` at once (one FFT over all of them)
    b = int(own.size)
    u = own - own.mean()
    v = peers - peers.mean(axis=1, keepdims=True)
    corr = fft.irfft(fft.rfft(u) * np.conj(fft.rfft(v, axis=1)), n=b, axis=1)
    shifts = np.argmax(corr, axis=1)
    best = corr[np.arange(peers.shape[0]), shifts]
    vv = np.einsum("ij,ij->i", v, v)
    norm = np.sqrt(float(u @ u) * vv)
    # (a constant template has no shape: exactly, not to its mean's rounding)
    ok = (np.ptp(peers, axis=1) > 0.0) & (float(np.ptp(own)) > 0.0)
    scales = np.where(ok, best / np.where(ok, vv, 1.0), 0.0)
    correlations = np.where(ok, best / np.where(ok, norm, 1.0), 0.0)
    return shifts, scales, correlations


def pool_templates(
    mean: np.ndarray,
    se: np.ndarray,
    peers: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    shared_se: np.ndarray | None = None,
    same_time_shifts: Sequence[int] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """A template pooled with its peers' (module docstring), and its standard error per bin.

    Args:
        mean: the wheel's template, bins in the order of rotation.
        se: its standard error per bin.
        peers: the other wheels' templates and standard errors, the same bins in their own
            angles (same direction of rotation).
        shared_se: the part of ``se`` (per bin, in quadrature) that peers in phase share: the
            spread over visits beyond the sensor noise. None: nothing is shared.
        same_time_shifts: per peer, the shift (``np.roll`` convention, bins) at which it
            visits the wheel's bins at the same time; a peer whose alignment shift is within
            ``PEER_PHASE_FRACTION`` of the period of it is in phase. None: no peer is.

    Without a usable peer the template and its standard error are returned unchanged.

    Raises:
        ValueError: ``same_time_shifts`` does not give one shift per peer.
    """
    if same_time_shifts is not None and len(same_time_shifts) != len(peers):
        raise ValueError(
            f"pool_templates: {len(same_time_shifts)} same-time shifts for {len(peers)} peers"
        )
    if not peers:
        return mean, se
    b = int(mean.size)
    peer_means = np.array([p[0] for p in peers], dtype=np.float64)
    peer_ses = np.array([p[1] for p in peers], dtype=np.float64)
    shifts, scales, correlations = _align(mean, peer_means)
    use = (correlations >= PEER_MIN_CORRELATION) & (scales > 0.0)
    if not use.any():
        return mean, se
    shifts, scales = shifts[use], scales[use, np.newaxis]
    # each peer rolled by its shift: row r, bin k holds the peer's bin k - shift[r]
    index = (np.arange(b)[np.newaxis, :] - shifts[:, np.newaxis]) % b
    rows = np.arange(shifts.size)[:, np.newaxis]
    shifted = peer_means[use][rows, index]
    peer_var = scales * scales * peer_ses[use][rows, index] ** 2
    predicted = scales * (shifted - shifted.mean(axis=1, keepdims=True)) + float(mean.mean())
    residual = mean - predicted
    noise = se * se + peer_var
    # the shape difference's variance per bin: the excess of the squared residual over the two
    # noises, averaged over the window, plus the standard error of that average (a mean of
    # `window` squared normal deviates has sqrt(2 / window) of their variance)
    window = _mismatch_window(b)
    excess, noise_mean = uniform_filter1d(
        np.stack((residual * residual - noise, noise)), window, axis=-1, mode="wrap"
    )
    mismatch = np.maximum(excess, 0.0) + math.sqrt(2.0 / window) * noise_mean
    if shared_se is not None and same_time_shifts is not None:
        # in phase: the rover's own motion is in the peer's error as in the template's
        lag = (shifts - np.asarray(same_time_shifts)[use]) % b
        in_phase = np.minimum(lag, b - lag) <= PEER_PHASE_FRACTION * b
        mismatch = mismatch + np.where(in_phase[:, np.newaxis], shared_se * shared_se, 0.0)
    weight = 1.0 / np.maximum(peer_var + mismatch, 1e-300)
    weight[residual * residual > PEER_CONSISTENCY_SIGMAS**2 * noise] = 0.0
    precision = 1.0 / np.maximum(se * se, 1e-300)
    denominator = precision + weight.sum(axis=0)
    pooled: np.ndarray = (mean * precision + (predicted * weight).sum(axis=0)) / denominator
    pooled_se: np.ndarray = 1.0 / np.sqrt(denominator)
    return pooled, pooled_se
