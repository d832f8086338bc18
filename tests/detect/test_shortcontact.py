"""The short-contact filter equals a literal transcription of the thesis loop (fig. 4.1)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from rimless.detect import ShortContactFilter, short_contact_filter


def thesis_loop(contact: np.ndarray, c_t: int, t_v: int) -> np.ndarray:
    """Sect. 4.1.2, per sample: borders of [t_i - t_v, t_i - t_v + c_t] zero -> zero inside."""
    C = contact.copy()
    for i in range(len(C)):
        a = i - t_v
        b = a + c_t
        if a < 0:
            continue
        if C[a] == 0 and C[b] == 0:
            for t in range(a + 1, b):
                if C[t] == 1:
                    C[t] = 0
    return C


@st.composite
def cases(draw: st.DrawFn) -> tuple[np.ndarray, int, int, list[int]]:
    c_t = draw(st.integers(1, 8))
    t_v = c_t + draw(st.integers(0, 5))
    bits = draw(st.lists(st.integers(0, 1), max_size=80))
    cuts = sorted(draw(st.lists(st.integers(0, len(bits)), max_size=4)))
    return np.array(bits, dtype=np.uint8), c_t, t_v, cuts


@settings(max_examples=300, deadline=None)
@given(cases())
def test_equals_thesis_loop_whole_and_chunked(case: tuple[np.ndarray, int, int, list[int]]) -> None:
    x, c_t, t_v, cuts = case
    expected = thesis_loop(x, c_t, t_v)
    got = short_contact_filter(x, contact_threshold_samples=c_t, verification_samples=t_v)
    np.testing.assert_array_equal(got, expected)
    f = ShortContactFilter(contact_threshold_samples=c_t, verification_samples=t_v)
    rows = [f.process(part) for part in np.split(x, cuts)]
    stream = np.concatenate(rows)
    assert stream.shape == x.shape
    np.testing.assert_array_equal(np.concatenate([stream[f.delay_samples :], f.flush()]), expected)


def test_known_answer() -> None:
    x = np.array([0, 1, 1, 0, 0, 1, 1, 1, 1, 1, 0, 0], dtype=np.uint8)
    got = short_contact_filter(x, contact_threshold_samples=3, verification_samples=3)
    np.testing.assert_array_equal(got, [0, 0, 0, 0, 0, 1, 1, 1, 1, 1, 0, 0])


def test_columns_are_independent() -> None:
    rng = np.random.default_rng(3)
    x = (rng.random((200, 3)) < 0.6).astype(np.uint8)
    got = short_contact_filter(x, contact_threshold_samples=5, verification_samples=7)
    for j in range(3):
        np.testing.assert_array_equal(got[:, j], thesis_loop(x[:, j], 5, 7))


@settings(max_examples=200, deadline=None)
@given(cases(), st.integers(1, 12))
def test_any_block_length_gives_the_same_result(
    case: tuple[np.ndarray, int, int, list[int]], block_rows: int
) -> None:
    x, c_t, t_v, _ = case
    x2 = np.stack([x, 1 - x], axis=1) if x.size else x.reshape(0, 2)
    want = short_contact_filter(x2, contact_threshold_samples=c_t, verification_samples=t_v)
    got = short_contact_filter(
        x2, contact_threshold_samples=c_t, verification_samples=t_v, block_rows=block_rows
    )
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got[:, 0], thesis_loop(x, c_t, t_v))
