"""Scores of a contact probability: known answers, pooling, reliability, bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rimless.errors import RimlessError
from rimless.evaluate import LOG_LOSS_EPS, probability_scores


def test_known_answers() -> None:
    truth = {"01": np.array([1, 1, 0, 0]), "02": np.array([1, 0])}
    # certain and right: Brier 0, log loss at the clip
    exact = probability_scores(truth, {k: v.astype(float) for k, v in truth.items()})
    assert exact.brier == 0.0
    assert exact.log_loss == pytest.approx(-math.log1p(-LOG_LOSS_EPS))
    # 0.5 everywhere: Brier 1/4, log loss log 2, one reliability bin holding every sample
    half = probability_scores(truth, {k: np.full(v.size, 0.5) for k, v in truth.items()})
    assert half.brier == pytest.approx(0.25)
    assert half.log_loss == pytest.approx(math.log(2.0))
    (only,) = half.reliability
    assert (only.low, only.high, only.n_samples) == (0.5, 0.6, 6)
    assert only.contact_fraction == pytest.approx(0.5)
    # the decision's Brier score is its error rate
    dec = {"01": np.array([1, 0, 0, 0]), "02": np.array([1, 1])}
    s = probability_scores(truth, {k: np.full(v.size, 0.5) for k, v in truth.items()}, decision=dec)
    assert s.brier_decision == pytest.approx(2 / 6)


def test_observable_restricts_and_bins_cover_every_sample() -> None:
    rng = np.random.default_rng(0)
    p = rng.uniform(0.0, 1.0, 1000)
    t = (rng.uniform(0.0, 1.0, 1000) < p).astype(int)  # calibrated by construction
    obs = np.ones(1000, dtype=bool)
    obs[:100] = False
    s = probability_scores({"01": t}, {"01": p}, observable={"01": obs}, bins=5)
    assert s.n_samples == 900
    assert sum(b.n_samples for b in s.reliability) == 900
    assert s.brier == pytest.approx(float(np.mean((p[100:] - t[100:]) ** 2)))
    for b in s.reliability:
        assert b.low <= b.mean_probability < b.high
        assert abs(b.contact_fraction - b.mean_probability) < 0.1


def test_bad_input_is_named() -> None:
    with pytest.raises(RimlessError, match="no ground truth"):
        probability_scores({}, {})
    with pytest.raises(RimlessError, match="no probability for wheel 01"):
        probability_scores({"01": np.zeros(3)}, {})
    with pytest.raises(RimlessError, match="wheel 01: probability outside"):
        probability_scores({"01": np.zeros(3)}, {"01": np.array([0.0, 1.5, 0.2])})
    with pytest.raises(RimlessError, match="wheel 01: truth"):
        probability_scores({"01": np.zeros(3)}, {"01": np.zeros(4)})
