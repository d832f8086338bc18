"""Pooling a gait-phase template with the other wheels': alignment, weights, known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rimless.detect import phasemap
from rimless.detect.phasemap import BINS, PhaseMap
from rimless.detect.pooling import align_peer, pool_templates

N = 3
PERIOD = 2.0 * math.pi / N


def _shape(bins: int = BINS, start: float = 0.15, stop: float = 0.65) -> np.ndarray:
    # a stance from `start` to `stop` of the period: a step up to 1, falling to -0.6
    frac = (np.arange(bins) + 0.5) / bins
    inside = (frac >= start) & (frac < stop)
    return np.where(inside, 1.0 - 1.6 * (frac - start) / (stop - start), 0.0)


def test_align_peer_known_answer() -> None:
    own = _shape()
    peer = 2.0 * np.roll(own, -7) + 0.3  # another encoder zero, twice the load, an offset
    shift, scale, correlation = align_peer(own, peer)
    assert shift == 7
    assert scale == pytest.approx(0.5)
    assert correlation == pytest.approx(1.0)


def test_align_peer_of_a_constant_template_has_no_correlation() -> None:
    shift, scale, correlation = align_peer(_shape(), np.full(BINS, 0.2))
    assert (scale, correlation) == (0.0, 0.0)
    assert 0 <= shift < BINS


def test_pool_templates_without_peers_is_the_template() -> None:
    own, se = _shape(), np.full(BINS, 0.1)
    pooled, pooled_se = pool_templates(own, se, [])
    np.testing.assert_array_equal(pooled, own)
    np.testing.assert_array_equal(pooled_se, se)


def test_pool_templates_ignores_a_peer_of_another_shape() -> None:
    # a lifted wheel (flat) and one walking the gait backwards correlate too little
    own, se = _shape(), np.full(BINS, 0.1)
    flat = (np.full(BINS, 0.2), se)
    mirrored = (-_shape(), se)
    pooled, pooled_se = pool_templates(own, se, [flat, mirrored])
    np.testing.assert_array_equal(pooled, own)
    np.testing.assert_array_equal(pooled_se, se)


def test_pool_templates_of_identical_gaits_keeps_the_template_and_narrows_its_error() -> None:
    own, se = _shape(), np.full(BINS, 0.1)
    peers = [(1.5 * np.roll(own, s) - 0.2, np.full(BINS, 0.15)) for s in (11, 48, 80)]
    pooled, pooled_se = pool_templates(own, se, peers)
    np.testing.assert_allclose(pooled, own, atol=1e-12)
    assert np.all(pooled_se < 0.6 * se)


def test_pool_templates_averages_independent_noise_away() -> None:
    rng = np.random.default_rng(4)
    truth = _shape()
    noise = 0.3
    own = truth + rng.normal(0.0, noise, BINS)
    se = np.full(BINS, noise)
    peers = []
    for s, a in zip((13, 30, 48, 61, 77), (0.8, 1.1, 1.0, 1.3, 0.9), strict=True):
        peer = a * np.roll(truth, -s) + 0.1 + rng.normal(0.0, noise, BINS)
        peers.append((peer, np.full(BINS, noise)))
    pooled, pooled_se = pool_templates(own, se, peers)
    own_rms = float(np.sqrt(np.mean((own - truth) ** 2)))
    pooled_rms = float(np.sqrt(np.mean((pooled - truth) ** 2)))
    assert pooled_rms < 0.6 * own_rms
    assert np.all(pooled_se < se)


def test_pool_templates_keeps_a_clean_templates_own_edge() -> None:
    # a clean template whose peer lifts off 10 bins later (a middle wheel's longer stance):
    # the bins between the two liftoffs stay the template's own
    own = _shape(stop=0.65)
    peer = _shape(stop=0.65 + 10 / BINS)
    se = np.full(BINS, 0.01)
    pooled, _ = pool_templates(own, se, [(peer, se)])
    edge = slice(round(0.65 * BINS), round(0.65 * BINS) + 10)
    assert np.max(np.abs(pooled[edge] - own[edge])) < 3.0 * 0.01


def test_pool_templates_in_phase_peers_do_not_average_the_shared_spread() -> None:
    # the same gait on three peers; the template's error is all spread over visits beyond the
    # sensor noise (the rover's own motion): a peer visiting the aligned bins at the same time
    # shares it, one half a period away does not
    own, se = _shape(), np.full(BINS, 0.1)
    peers = [(np.roll(own, s), np.full(BINS, 0.1)) for s in (11, 48, 80)]
    shifts = [(BINS - s) % BINS for s in (11, 48, 80)]  # align_peer's shifts of these peers
    half = [(s + BINS // 2) % BINS for s in shifts]
    _, apart = pool_templates(own, se, peers, shared_se=se, same_time_shifts=half)
    _, together = pool_templates(own, se, peers, shared_se=se, same_time_shifts=shifts)
    _, nothing_shared = pool_templates(own, se, peers, same_time_shifts=shifts)
    np.testing.assert_array_equal(apart, nothing_shared)
    assert np.all(together > apart)
    assert np.all(together < se)
    # a shift within PEER_PHASE_FRACTION of the period is in phase too
    near = [s + 3 for s in shifts]
    _, close = pool_templates(own, se, peers, shared_se=se, same_time_shifts=near)
    np.testing.assert_array_equal(close, together)


def test_pool_templates_wants_one_same_time_shift_per_peer() -> None:
    own, se = _shape(), np.full(BINS, 0.1)
    with pytest.raises(ValueError, match="2 same-time shifts for 1 peers"):
        pool_templates(own, se, [(own, se)], shared_se=se, same_time_shifts=[0, 1])


_values = st.lists(
    st.floats(min_value=-1.0, max_value=1.0, allow_nan=False), min_size=24, max_size=24
)


@settings(max_examples=50, deadline=None)
@given(own=_values, peer=_values, se=st.floats(min_value=1e-3, max_value=1.0))
def test_pool_templates_is_a_weighted_mean_with_a_smaller_error(
    own: list[float], peer: list[float], se: float
) -> None:
    mean = np.array(own)
    other = np.array(peer)
    err = np.full(mean.size, se)
    pooled, pooled_se = pool_templates(mean, err, [(other, err)])
    shift, scale, correlation = align_peer(mean, other)
    assert np.all(pooled_se <= err * (1.0 + 1e-12))
    if correlation < 0.5 or scale <= 0.0:
        np.testing.assert_array_equal(pooled, mean)
        return
    shifted = np.roll(other, shift)
    predicted = scale * (shifted - shifted.mean()) + mean.mean()
    low = np.minimum(mean, predicted) - 1e-9
    high = np.maximum(mean, predicted) + 1e-9
    assert np.all((pooled >= low) & (pooled <= high))


def _tripod(motors: int, cycles: int, spc: int, noise: float, seed: int) -> tuple[np.ndarray, ...]:
    # `motors` wheels on a tripod gait (alternate wheels half a period apart), each with its own
    # encoder zero, load and offset; contact from 15 % to 65 % of the gait's period
    rng = np.random.default_rng(seed)
    k = np.arange(cycles * spc)
    gait = (k + 0.5) * PERIOD / spc
    zero = rng.uniform(0.0, PERIOD, motors)
    load = rng.uniform(0.7, 1.3, motors)
    offset = rng.uniform(-0.1, 0.1, motors)
    pos = np.empty((k.size, motors))
    cur = np.empty((k.size, motors))
    truth = np.empty((k.size, motors), dtype=np.uint8)
    for i in range(motors):
        frac = np.mod(gait + (PERIOD / 2.0) * (i % 2), PERIOD) / PERIOD
        z = (frac >= 0.15) & (frac < 0.65)
        curve = np.where(z, 1.0 - 1.6 * (frac - 0.15) / 0.5, 0.0)
        pos[:, i] = gait + zero[i]
        cur[:, i] = 0.2 + offset[i] + load[i] * curve + rng.normal(0.0, noise, k.size)
        truth[:, i] = z
    return pos, cur, truth, offset


def _map_errors(motors: int, *, noise: float) -> float:
    # the fraction of the last cycles' samples at which the map's label is wrong
    cycles, spc = 24, 64
    pos, cur, truth, offset = _tripod(motors, cycles, spc, noise, seed=3)
    pm = PhaseMap(motors, N, crossing_margin=3.0)
    ones = np.ones(motors)
    yes = np.ones(motors, dtype=bool)
    wrong = 0
    counted = 0
    for k in range(pos.shape[0]):
        dphi = pos[k] - pos[k - 1] if k else np.zeros(motors)
        sigma = np.full(motors, noise)
        pm.step(pos[k], dphi, ones, cur[k], sigma, ones, 0.2 + offset, yes, yes)
        if k >= (cycles - 8) * spc:
            lab, _ = pm.predict()
            wrong += int(np.count_nonzero(lab != truth[k]))
            counted += motors
    return wrong / counted


@pytest.mark.parametrize("pooled", [True, False])
def test_phase_map_pools_the_wheels_of_a_noisy_gait(
    pooled: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # six wheels of a tripod with noise as large against the contact amplitude as at current
    # gain 0.1: pooled, the map's labels are right more often than each wheel's own; with the
    # pooling monkeypatched out the same run is worse, so the test can fail
    if not pooled:
        monkeypatch.setattr(phasemap, "pool_templates", lambda mean, se, _peers, **_k: (mean, se))
    errors = _map_errors(6, noise=0.5)
    if pooled:
        assert errors < 0.05, errors
    else:
        assert errors > 0.05, errors
