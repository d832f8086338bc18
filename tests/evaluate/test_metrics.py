"""Metrics against hand-computed answers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linear_sum_assignment

from rimless.errors import RimlessError
from rimless.evaluate import (
    ERROR_KINDS,
    align_labels,
    error_kind_counts,
    evaluate,
    match_touchdowns,
    touchdown_onsets,
)


def test_per_sample_scores_by_hand() -> None:
    truth = {"01": np.array([0, 0, 1, 1, 1, 1, 0, 0, 1, 1])}
    det = {"01": np.array([0, 1, 1, 1, 0, 1, 0, 0, 0, 1])}
    ev = evaluate(truth, det, sample_rate_hz=100.0, match_window_s=0.02, min_air_s=0.0)
    m = ev.per_wheel["01"]
    # TP 4 (2,3,5,9)  FP 1 (1)  FN 2 (4,8)  TN 3 (0,6,7)
    assert (m.true_positive, m.false_positive, m.false_negative, m.true_negative) == (4, 1, 2, 3)
    assert m.accuracy == pytest.approx(0.7)
    assert m.precision == pytest.approx(0.8)
    assert m.recall == pytest.approx(4 / 6)
    assert m.f1 == pytest.approx(8 / 11)
    assert m.iou == pytest.approx(4 / 7)
    assert m.balanced_accuracy == pytest.approx((4 / 6 + 3 / 4) / 2)
    # touchdowns: true at 2, 8; detected at 1, 5, 9 -> 2~1 (-10 ms), 8~9 (+10 ms); 5 false
    assert (m.touchdowns_true, m.touchdowns_matched, m.touchdowns_false) == (2, 2, 1)
    assert m.touchdowns_missed == 0
    assert m.latency_ms_median == pytest.approx(0.0)
    np.testing.assert_array_equal(ev.error_timeline["01"], [0, 1, 0, 0, -1, 0, 0, 0, -1, 0])
    assert ev.pooled.accuracy == pytest.approx(0.7)


def test_observable_mask_and_pooling() -> None:
    truth = {"01": np.array([1, 1, 0, 0]), "02": np.array([0, 1, 1, 1])}
    det = {"01": np.array([0, 1, 0, 0]), "02": np.array([0, 0, 1, 1])}
    obs = {"01": np.array([False, True, True, True]), "02": np.ones(4, dtype=bool)}
    ev = evaluate(truth, det, sample_rate_hz=10.0, observable=obs)
    assert ev.per_wheel["01"].accuracy == 1.0
    assert ev.per_wheel["01"].n_samples == 3
    assert ev.error_timeline["01"][0] == 0
    assert ev.pooled.n_samples == 7
    assert ev.pooled.accuracy == pytest.approx(6 / 7)
    # wheel 02: true onset at 1, detected at 2: 100 ms late at 10 Hz
    assert ev.per_wheel["02"].latency_ms_median == pytest.approx(100.0)
    d = ev.to_dict()
    assert d["per_wheel"]["01"]["precision"] == 1.0
    assert d["per_wheel"]["01"]["latency_ms_median"] is None  # no touchdowns: NaN -> None
    # the wrong samples by kind: wheel 02's late touchdown (air before, contact after); wheel
    # 01's unobservable first sample is no error
    assert ev.wrong_by_kind("02") == {**dict.fromkeys(ERROR_KINDS, 0), "touchdown late": 1}
    assert sum(ev.wrong_by_kind("01").values()) == 0
    assert ev.wrong_by_kind() == ev.wrong_by_kind("02")
    np.testing.assert_array_equal(
        ev.error_kinds["02"], error_kind_counts(truth["02"], det["02"], np.ones(4, dtype=bool))
    )


def test_onsets_and_matching() -> None:
    np.testing.assert_array_equal(touchdown_onsets([1, 0, 1, 1, 0, 1]), [2, 5])
    np.testing.assert_array_equal(touchdown_onsets([0, 1, 0, 1], [True, True, False, True]), [1])
    ti, di = match_touchdowns([10, 20, 30], [8, 19, 21, 50], window_samples=3)
    np.testing.assert_array_equal(ti, [0, 1])
    np.testing.assert_array_equal(di, [0, 1])


@settings(max_examples=300, deadline=None)
@given(
    true=st.lists(st.integers(0, 120), max_size=12, unique=True),
    detected=st.lists(st.integers(0, 120), max_size=12, unique=True),
    window=st.integers(0, 30),
)
def test_matching_is_the_best_one_to_one_within_the_window(
    true: list[int], detected: list[int], window: int
) -> None:
    """Against an independent oracle, the assignment problem over every pair (not only the
    order-preserving ones): the same number of pairs and the same total distance."""
    t, d = np.sort(np.asarray(true, dtype=np.int64)), np.sort(np.asarray(detected, dtype=np.int64))
    ti, di = match_touchdowns(t, d, window_samples=window)
    dist = np.abs(t[ti] - d[di])
    assert (dist <= window).all()
    assert (np.diff(ti) > 0).all()  # one to one, in time order
    assert (np.diff(di) > 0).all()
    want_pairs, want_distance = 0, 0
    if t.size and d.size:
        gap = np.abs(t[:, None] - d[None, :])
        big = (window + 1) * (t.size + 1)  # one more pair outweighs any distance
        cost = np.where(gap <= window, gap - big, 0)
        rows, cols = linear_sum_assignment(cost)
        keep = gap[rows, cols] <= window
        want_pairs, want_distance = int(keep.sum()), int(gap[rows, cols][keep].sum())
    assert (ti.size, int(dist.sum())) == (want_pairs, want_distance)


def test_one_missed_touchdown_does_not_shift_the_later_matches() -> None:
    """Onsets 23 samples apart, closer than the 25-sample window (six spokes at 4.5 rad/s),
    each detected one sample late but the third missed: one touchdown missed and every other
    matched at 10 ms. Matching each true onset in time order to the earliest free detected
    onset, as until 2026-12-22, matched the third to the fourth's detection and every later
    one to its successor's: 220-230 ms."""
    true = 100 + 23 * np.arange(20)
    detected = np.delete(true + 1, 2)
    ti, di = match_touchdowns(true, detected, window_samples=25)
    np.testing.assert_array_equal(ti, np.delete(np.arange(20), 2))
    np.testing.assert_array_equal(detected[di] - true[ti], 1)


def test_matching_refuses_unsorted_onsets_and_a_negative_window() -> None:
    with pytest.raises(RimlessError, match="detected_onsets"):
        match_touchdowns([1, 5], [6, 2], window_samples=3)
    with pytest.raises(RimlessError, match="window_samples"):
        match_touchdowns([1, 5], [2, 6], window_samples=-1)


def test_short_air_phases_are_not_touchdowns() -> None:
    # air runs before the onsets: 2 (start counts as air), 1, 3, 2
    x = [0, 0, 1, 1, 0, 1, 1, 0, 0, 0, 1, 0, 0, 1]
    np.testing.assert_array_equal(touchdown_onsets(x), [2, 5, 10, 13])
    np.testing.assert_array_equal(touchdown_onsets(x, min_air_samples=2), [2, 10, 13])
    np.testing.assert_array_equal(touchdown_onsets(x, min_air_samples=3), [10])
    # evaluate: 30 ms at 100 Hz is three samples; the same rule for truth and detection
    truth = {"01": np.array(x)}
    det = {"01": np.array(x)}
    m = evaluate(truth, det, sample_rate_hz=100.0).per_wheel["01"]
    assert (m.touchdowns_true, m.touchdowns_matched, m.touchdowns_false) == (1, 1, 0)
    m0 = evaluate(truth, det, sample_rate_hz=100.0, min_air_s=0.0).per_wheel["01"]
    assert m0.touchdowns_true == 4
    assert m.accuracy == m0.accuracy == 1.0  # sample scores use the raw contact


def test_nan_when_undefined() -> None:
    ev = evaluate({"01": np.zeros(5)}, {"01": np.zeros(5)}, sample_rate_hz=100.0)
    m = ev.per_wheel["01"]
    assert m.accuracy == 1.0
    assert math.isnan(m.precision)
    assert math.isnan(m.touchdown_recall)
    assert m.balanced_accuracy == 1.0


def test_errors() -> None:
    with pytest.raises(RimlessError, match="02"):
        evaluate({"02": np.zeros(3)}, {"01": np.zeros(3)}, sample_rate_hz=100.0)
    with pytest.raises(RimlessError, match="differ"):
        evaluate({"01": np.zeros(3)}, {"01": np.zeros(4)}, sample_rate_hz=100.0)


def test_align_labels_sample_and_hold() -> None:
    label_t = np.array([0.0, 1 / 60, 2 / 60, 3 / 60])
    labels = np.array([0, 1, 1, 0])
    target = np.array([0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.06])
    # latest label at or before: 0,0,1,1,2,3(0.05>=0.05),3
    np.testing.assert_array_equal(align_labels(label_t, labels, target), [0, 0, 1, 1, 1, 0, 0])
    np.testing.assert_array_equal(align_labels([1.0], [1], [0.0, 2.0]), [1, 1])
