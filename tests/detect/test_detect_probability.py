"""The contact probability of ``ours``: Bayes' rule on its decision and the sample's residual."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rimless.detect import detect
from rimless.detect.probability import EVIDENCE_WEIGHT, LAYER_ERROR, contact_probability
from rimless.detect.synthetic import synthetic_recording

BAND = 0.25  # th = BAND_FRACTION A at A = 1
KW = {"band": BAND, "amplitude": 1.0, "k_sigma": 3.0, "amplitude_quantile": 0.9}


def test_prior_alone_without_evidence() -> None:
    for layer, err in LAYER_ERROR.items():
        assert contact_probability(1, prior_error=err, residual=None, **KW) == 1.0 - err, layer
        assert contact_probability(0, prior_error=err, residual=None, **KW) == err


def test_known_answer_at_zero_residual() -> None:
    # y = 0: air N(0, s^2) with s = th / 3, contact uniform on +-A / 0.9 (full height at 0):
    # likelihood ratio (2 A_c) / (sqrt(2 pi) s), weighted by EVIDENCE_WEIGHT in the log
    s = BAND / 3.0
    a_c = 1.0 / 0.9
    ratio = (2.0 * a_c / (math.sqrt(2.0 * math.pi) * s)) ** EVIDENCE_WEIGHT
    # (the blurred uniform at its centre is 1 - 2 Phi(-a_c / s) of its height: ~1 - 1e-40)
    for decision, prior in ((1, 0.89), (0, 0.11)):
        want = prior / (prior + (1.0 - prior) * ratio)
        got = contact_probability(decision, prior_error=0.11, residual=0.0, **KW)
        assert math.isclose(got, want, rel_tol=1e-12)


def test_far_out_residual_is_contact_whatever_the_decision() -> None:
    for y in (1.0, 3.0, 50.0, -1.0, -50.0):
        assert contact_probability(0, prior_error=0.11, residual=y, **KW) > 0.999


def test_predicted_value_keeps_contact() -> None:
    # the foot upright: contact predicts ~0 too, so the residual lowers the decision less
    plain = contact_probability(1, prior_error=0.25, residual=0.0, **KW)
    pred = contact_probability(1, prior_error=0.25, residual=0.0, expected=0.0, **KW)
    assert pred > 0.5 > plain


@given(
    st.integers(0, 1),
    st.sampled_from(sorted(LAYER_ERROR.values())),
    st.floats(0.0, 100.0, allow_nan=False),
    st.floats(0.0, 100.0, allow_nan=False),
)
def test_probability_bounded_and_monotone(decision: int, err: float, y: float, dy: float) -> None:
    # in [0, 1], and (with no prediction) non-decreasing in |residual|
    lo = contact_probability(decision, prior_error=err, residual=y, **KW)
    hi = contact_probability(decision, prior_error=err, residual=y + dy, **KW)
    assert 0.0 <= lo <= 1.0
    assert hi >= lo - 1e-12


def test_ours_probability_is_consistent_with_its_decision() -> None:
    rec = synthetic_recording(gait="tripod", duration_s=8.0, seed=4, gain=1.0)
    res = detect(rec, method="ours", online=True)
    for mid in rec.motor_ids:
        p = np.asarray(res.probability[mid])
        z = np.asarray(res.contact[mid])
        assert np.all((p >= 0.0) & (p <= 1.0))
        assert np.mean((p > 0.5) == (z == 1)) > 0.95
        # not the decision as a float: a probability with intermediate values
        assert np.mean((p > 0.02) & (p < 0.98)) > 0.05
