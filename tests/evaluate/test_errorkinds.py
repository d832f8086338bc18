"""Wrong decisions by kind and run length (rimless.evaluate.errorkinds)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rimless.errors import RimlessError
from rimless.evaluate import ERROR_KINDS, ERROR_LENGTHS_SAMPLES, error_kind_counts


def _row(kind: str) -> int:
    return ERROR_KINDS.index(kind)


def _oracle(truth: list[bool], got: list[bool], obs: list[bool]) -> np.ndarray:
    # a literal transcription: walk the samples, collect each run of one kind of wrong
    # decision, look at the samples beside it
    counts = np.zeros((len(ERROR_KINDS), len(ERROR_LENGTHS_SAMPLES) + 1), dtype=np.int64)
    n = len(truth)
    k = 0
    while k < n:
        if not obs[k] or got[k] == truth[k]:
            k += 1
            continue
        start = k
        while k < n and obs[k] and got[k] != truth[k] and got[k] == got[start]:
            k += 1
        inside = truth[start]
        before = truth[start - 1] if start > 0 and obs[start - 1] else inside
        after = truth[k] if k < n and obs[k] else inside
        if got[start]:  # contact in the air
            kind = {
                (False, True): "touchdown early",
                (True, False): "liftoff late",
                (True, True): "air gap bridged",
                (False, False): "false stance",
            }[(before, after)]
        else:
            kind = {
                (False, True): "touchdown late",
                (True, False): "liftoff early",
                (True, True): "air gap in a stance",
                (False, False): "stance missed",
            }[(before, after)]
        length = k - start
        column = sum(length > limit for limit in ERROR_LENGTHS_SAMPLES)
        counts[_row(kind), column] += length
    return counts


def test_each_wrong_run_is_told_by_the_truth_beside_it() -> None:
    """A hand-made wheel: wrong runs of five kinds, each where the truth beside it says."""
    truth = np.array([0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 1, 0, 1, 1, 0, 0, 0, 0, 0, 0], dtype=bool)
    got = np.array([0, 1, 1, 1, 0, 0, 1, 0, 0, 1, 1, 1, 1, 0, 0, 0, 1, 1, 0, 0], dtype=bool)
    obs = np.ones(truth.size, dtype=bool)
    counts = error_kind_counts(truth, got, obs)
    expected = np.zeros_like(counts)
    expected[_row("touchdown early"), 0] = 1  # sample 1: air before, contact after
    expected[_row("liftoff early"), 0] = 2 + 1  # 4-5 and 13: contact before, air after
    expected[_row("liftoff late"), 0] = 1  # 6: contact before, air after
    expected[_row("air gap bridged"), 0] = 1  # 11: contact on both sides
    expected[_row("false stance"), 0] = 2  # 16-17: air on both sides
    np.testing.assert_array_equal(counts, expected)
    # an unobservable neighbour is no evidence: the truth inside the run stands in for it
    obs[14] = False
    counts = error_kind_counts(truth, got, obs)
    assert counts[_row("air gap in a stance"), 0] == 1  # 13: contact, then unobservable
    assert counts[_row("liftoff early"), 0] == 2
    # a long air phase held in contact, counted in the last column by its length
    truth = np.r_[np.ones(5), np.zeros(40), np.ones(5)].astype(bool)
    counts = error_kind_counts(truth, np.ones(50, dtype=bool), np.ones(50, dtype=bool))
    assert counts[_row("air gap bridged"), -1] == 40
    assert counts.sum() == 40
    # and a stance published air whole
    counts = error_kind_counts(~truth, np.zeros(50, dtype=bool), np.ones(50, dtype=bool))
    assert counts[_row("stance missed"), -1] == 40
    assert counts.sum() == 40


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.booleans(), st.booleans(), st.booleans()), max_size=80))
def test_counts_equal_a_literal_walk_and_sum_to_the_wrong_samples(
    rows: list[tuple[bool, bool, bool]],
) -> None:
    truth = [r[0] for r in rows]
    got = [r[1] for r in rows]
    obs = [r[2] for r in rows]
    counts = error_kind_counts(
        np.array(truth, dtype=bool), np.array(got, dtype=bool), np.array(obs, dtype=bool)
    )
    np.testing.assert_array_equal(counts, _oracle(truth, got, obs))
    wrong = sum(o and g != t for t, g, o in rows)
    assert counts.sum() == wrong
    # published air in contact in the first four rows, contact in the air in the last four
    assert counts[:4].sum() == sum(o and t and not g for t, g, o in rows)


def test_bad_input_is_refused() -> None:
    with pytest.raises(RimlessError, match="1-D, alike"):
        error_kind_counts(np.zeros(3), np.zeros(4), np.ones(3))
    with pytest.raises(RimlessError, match="lengths"):
        error_kind_counts(np.zeros(3), np.zeros(3), np.ones(3), lengths=(10, 3))
