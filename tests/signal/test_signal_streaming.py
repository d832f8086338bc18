"""Streaming Savitzky-Golay: exactness, an independent polyfit oracle, chunked == whole."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rimless.signal import EvaluateAt, StreamingSavgol, savgol_smooth


def _oracle(
    x: np.ndarray, *, window: int, order: int, deriv: int, dt: float, centre: bool
) -> np.ndarray:
    """np.polyfit over the trailing window (or the samples seen), per sample: slow, independent."""
    h = (window - 1) // 2
    out = np.empty_like(x)
    for k in range(x.size):
        lo = max(0, k - window + 1)
        idx = np.arange(lo, k + 1)
        p = min(order, idx.size - 1)
        at = max(k - h, 0) if centre else k
        tt = (idx - at) * dt  # centred on the evaluation point: well conditioned
        poly = np.polynomial.Polynomial.fit(tt, x[idx], p, domain=[-1, 1], window=[-1, 1])
        out[k] = poly.deriv(deriv)(0.0) if deriv else poly(0.0)
    return out


@pytest.mark.parametrize("evaluate_at", ["newest", "centre"])
@pytest.mark.parametrize("deriv", [0, 1, 2])
def test_streaming_matches_polyfit_oracle(evaluate_at: EvaluateAt, deriv: int) -> None:
    rng = np.random.default_rng(3)
    x = rng.normal(size=80)
    dt = 0.01
    f = StreamingSavgol(window=11, order=3, deriv=deriv, delta_s=dt, evaluate_at=evaluate_at)
    y = f.process(x)
    expected = _oracle(x, window=11, order=3, deriv=deriv, dt=dt, centre=evaluate_at == "centre")
    scale = np.max(np.abs(expected))
    np.testing.assert_allclose(y, expected, rtol=1e-9, atol=1e-9 * scale)


@pytest.mark.parametrize("evaluate_at", ["newest", "centre"])
@pytest.mark.parametrize("deriv", [0, 1, 2])
@pytest.mark.parametrize("degree", [0, 2, 4])
def test_streaming_exact_on_polynomials(evaluate_at: EvaluateAt, deriv: int, degree: int) -> None:
    dt = 0.01
    t = np.arange(200) * dt
    p = np.polynomial.Polynomial([0.5, -1.0, 2.0, 0.7, -0.3][: degree + 1])
    f = StreamingSavgol(window=51, order=4, deriv=deriv, delta_s=dt, evaluate_at=evaluate_at)
    y = f.process(p(t))
    target_t = t - f.delay_samples * dt
    expected = p.deriv(deriv)(target_t) if deriv else p(target_t)
    # From the first full window on the fit is exact for degree <= order.
    np.testing.assert_allclose(y[50:], expected[50:], rtol=1e-7, atol=1e-7)
    # The warm-up is exact too once it has degree + 1 samples (newest: at sample k).
    if evaluate_at == "newest":
        np.testing.assert_allclose(y[degree:], expected[degree:], rtol=1e-6, atol=1e-6)


def test_centre_equals_offline_delayed() -> None:
    rng = np.random.default_rng(4)
    x = rng.normal(size=(400, 6))
    for deriv in (0, 1):
        f = StreamingSavgol(window=51, order=4, deriv=deriv, evaluate_at="centre")
        assert f.delay_samples == 25
        y = f.process(x)
        offline = savgol_smooth(x, window=51, order=4, deriv=deriv)
        np.testing.assert_allclose(y[50:], offline[25:-25], rtol=1e-9, atol=1e-9)


def test_newest_has_no_delay_and_first_outputs() -> None:
    f = StreamingSavgol(window=51, order=4)
    assert f.delay_samples == 0
    x = np.array([3.0, 5.0, 4.0])
    y = f.process(x)
    assert y[0] == pytest.approx(3.0)  # one sample: degree-0 fit
    assert y[1] == pytest.approx(5.0)  # two samples: a line through both
    d = StreamingSavgol(window=51, order=4, deriv=1)
    assert d.process(x)[0] == 0.0


def test_multichannel_equals_per_channel() -> None:
    rng = np.random.default_rng(5)
    x = rng.normal(size=(120, 6))
    y = StreamingSavgol(window=21, order=3).process(x)
    for j in range(6):
        col = StreamingSavgol(window=21, order=3).process(x[:, j])
        np.testing.assert_allclose(y[:, j], col, rtol=1e-12, atol=1e-12)


def test_state_reset_and_restore() -> None:
    rng = np.random.default_rng(6)
    x = rng.normal(size=100)
    f = StreamingSavgol(window=9, order=2)
    whole = f.process(x)
    f.reset()
    assert f.state.n_seen == 0
    first = f.process(x[:40])
    snap = f.state
    assert snap.n_seen == 40
    assert snap.history is not None
    assert snap.history.shape == (8,)
    rest = f.process(x[40:])
    g = StreamingSavgol(window=9, order=2)
    g.restore(snap)
    np.testing.assert_array_equal(g.process(x[40:]), rest)
    np.testing.assert_array_equal(np.concatenate([first, rest]), whole)


def test_channel_shape_mismatch_is_refused() -> None:
    f = StreamingSavgol(window=5, order=2)
    f.process(np.zeros((3, 6)))
    with pytest.raises(ValueError, match="channel shape"):
        f.process(np.zeros((3, 5)))


def test_streaming_reduces_noise_causally() -> None:
    rng = np.random.default_rng(7)
    t = np.arange(3000) * 0.01
    clean = np.sin(2 * math.pi * 0.3 * t)
    y = StreamingSavgol().process(clean + rng.normal(scale=0.2, size=t.size))
    assert np.std(y[50:] - clean[50:]) < 0.2 / 1.5


def _cuts(n: int) -> st.SearchStrategy[list[int]]:
    return st.lists(st.integers(min_value=0, max_value=n), max_size=12).map(sorted)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    n=st.integers(min_value=0, max_value=160),
    data=st.data(),
    window=st.sampled_from([1, 2, 5, 11, 51]),
    evaluate_at=st.sampled_from(["newest", "centre"]),
    deriv=st.integers(min_value=0, max_value=2),
    channels=st.sampled_from([(), (6,)]),
)
def test_chunked_equals_whole(
    n: int,
    data: st.DataObject,
    window: int,
    evaluate_at: EvaluateAt,
    deriv: int,
    channels: tuple[int, ...],
) -> None:
    if evaluate_at == "centre" and window % 2 == 0:
        window += 1
    order = min(4, window - 1)
    cuts = data.draw(_cuts(n))
    x = np.random.default_rng(n).normal(size=(n, *channels))
    whole = StreamingSavgol(
        window=window, order=order, deriv=deriv, evaluate_at=evaluate_at
    ).process(x)
    f = StreamingSavgol(window=window, order=order, deriv=deriv, evaluate_at=evaluate_at)
    pieces = [f.process(x[a:b]) for a, b in zip([0, *cuts], [*cuts, n], strict=True)]
    chunked = np.concatenate(pieces, axis=0)
    assert chunked.shape == x.shape
    np.testing.assert_array_equal(chunked, whole)
