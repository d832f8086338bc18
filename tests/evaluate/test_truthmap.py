"""The ground truth's own gait-phase map (rimless.evaluate.truthmap)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rimless.errors import RimlessError
from rimless.evaluate import TRUTH_MAP_BINS, truth_phase_labels, truth_phase_map


def test_truth_map_recovers_a_pattern_of_the_spoke_angle() -> None:
    spokes = 3
    period = 2 * math.pi / spokes
    position = np.linspace(0.0, 20 * period, 20_000, endpoint=False) + 5.0
    truth = np.mod(position, period) < 0.4 * period
    everything = np.ones(truth.size, dtype=bool)
    bins, frac = truth_phase_map(position, truth, everything, spoke_count=spokes)
    edge = int(0.4 * TRUTH_MAP_BINS)  # the one bin the pattern's edge falls in
    np.testing.assert_array_equal(frac[:edge], 1.0)
    np.testing.assert_array_equal(frac[edge + 1 :], 0.0)
    assert bins.min() >= 0
    assert bins.max() == TRUTH_MAP_BINS - 1
    labels = truth_phase_labels(position, truth, everything, spoke_count=spokes)
    assert np.mean(labels == truth) > 0.995
    # the map is the majority per bin: no labelling by the angle alone agrees better
    rng = np.random.default_rng(1)
    noisy = truth ^ (rng.random(truth.size) < 0.2)
    got = truth_phase_labels(position, noisy, everything, spoke_count=spokes)
    assert np.mean(got == noisy) == pytest.approx(0.8, abs=0.01)
    np.testing.assert_array_equal(got, labels)


def test_truth_map_counts_only_the_observable_samples() -> None:
    position = np.array([0.1, 0.1, 0.1, 3.0])
    truth = np.array([True, False, False, True])
    observable = np.array([True, False, False, True])
    bins, frac = truth_phase_map(position, truth, observable, spoke_count=1, bins=4)
    assert bins.tolist() == [0, 0, 0, 1]
    assert frac.tolist() == [1.0, 1.0, 0.0, 0.0]  # (bins without samples: 0)
    with pytest.raises(RimlessError, match="alike"):
        truth_phase_map(position, truth[:3], observable, spoke_count=1)
    with pytest.raises(RimlessError, match="spoke_count"):
        truth_phase_map(position, truth, observable, spoke_count=0)
