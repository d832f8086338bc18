"""Ripple removal: known answers, an independent weighted-least-squares oracle, chunked == whole."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rimless.signal import RippleCanceller, remove_ripple

GEAR = 66.0


def _drive(
    *,
    seconds: float = 20.0,
    speed_rad_s: float = 1.0,
    ripple_a: float = 0.045,
    phase_rad: float = 0.7,
    noise_a: float = 0.05,
    gear: float = GEAR,
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A wheel at constant speed, 100 Hz: a three-spoked contact curve (a bump and steps at the
    same spoke angle every period) plus the ripple and white noise; (current, position,
    enabled, ripple alone)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * 100)) / 100.0
    pos = speed_rad_s * t + 0.3
    theta = np.mod(pos, 2.0 * math.pi / 3.0) / (2.0 * math.pi / 3.0)
    contact = (theta > 0.2) & (theta < 0.7)
    load = np.where(contact, 0.1 + 0.3 * np.sin(math.pi * (theta - 0.2) / 0.5), 0.0)
    ripple = ripple_a * np.sin(gear * pos + phase_rad)
    current = 0.05 + load + ripple + rng.normal(0.0, noise_a, t.size)
    return current, pos, np.ones(t.size, dtype=bool), ripple


def test_recovers_amplitude_and_phase_despite_steps_at_a_fixed_phase() -> None:
    cur, pos, en, ripple = _drive()
    c = RippleCanceller(1, gear_ratio=GEAR)
    out = c.process(cur[:, None], pos[:, None], en[:, None])
    a, b = c.coefficients_a()[0]
    assert math.hypot(a, b) == pytest.approx(0.045, rel=0.1)
    assert math.atan2(b, a) == pytest.approx(0.7, abs=0.1)
    # over the second half the ripple left is a small fraction of what it was
    half = cur.size // 2
    left = out.current_a[half:, 0] - (cur[half:] - ripple[half:])
    assert np.std(left) < 0.2 * np.std(ripple[half:])


def test_no_ripple_leaves_the_current_as_it_is() -> None:
    cur, pos, en, _ = _drive(ripple_a=0.0, seed=1)
    out = remove_ripple(cur, pos, en, gear_ratio=GEAR)
    # the fit is used only while significant: mostly not at all, and never much
    assert np.mean(out.ripple_a == 0.0) > 0.9
    assert np.max(np.abs(out.ripple_a)) < 0.02


def test_nothing_is_removed_before_min_revolutions() -> None:
    cur, pos, en, _ = _drive(speed_rad_s=0.5)
    c = RippleCanceller(1, gear_ratio=GEAR, min_revolutions=4.0)
    out = c.process(cur[:, None], pos[:, None], en[:, None])
    rotor_rev = GEAR * (pos - pos[0]) / (2.0 * math.pi)
    assert np.all(out.ripple_a[rotor_rev < 3.9, 0] == 0.0)
    assert np.any(out.ripple_a[rotor_rev > 10.0, 0] != 0.0)


def _oracle(
    cur: np.ndarray, pos: np.ndarray, *, gear: float, memory_rev: float, k: int
) -> tuple[float, float]:
    """Weighted least squares of the differences up to sample k, the weights recomputed from
    the rotor angle turned since each sample: slow, independent of the recursion. (The first
    difference only starts the robust scale: differences 2..k are fitted.)"""
    rotor = gear * pos
    u = np.diff(np.sin(rotor))[1:k]
    v = np.diff(np.cos(rotor))[1:k]
    d = np.diff(cur)[1:k]
    turned = np.concatenate(([0.0], np.cumsum(np.abs(np.diff(rotor)))))
    w = np.exp(-(turned[k] - turned[2 : k + 1]) / (2.0 * math.pi * memory_rev))
    design = np.column_stack((u, v)) * np.sqrt(w)[:, None]
    coef, *_ = np.linalg.lstsq(design, d * np.sqrt(w), rcond=None)
    return float(coef[0]), float(coef[1])


@pytest.mark.parametrize("k", [50, 333, 999])
def test_matches_a_weighted_least_squares_oracle(k: int) -> None:
    cur, pos, en, _ = _drive(seconds=10.0, speed_rad_s=0.8, seed=2)
    c = RippleCanceller(1, gear_ratio=GEAR, memory_revolutions=7.0, clip_sigmas=math.inf)
    c.process(cur[: k + 1, None], pos[: k + 1, None], en[: k + 1, None])
    a, b = c.coefficients_a()[0]
    ea, eb = _oracle(cur, pos, gear=GEAR, memory_rev=7.0, k=k)
    assert a == pytest.approx(ea, rel=1e-9, abs=1e-12)
    assert b == pytest.approx(eb, rel=1e-9, abs=1e-12)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cuts=st.lists(st.integers(min_value=0, max_value=600), max_size=6))
def test_chunked_equals_whole(cuts: list[int]) -> None:
    cur, pos, en, _ = _drive(seconds=6.0, seed=3)
    cur2 = np.column_stack((cur, cur[::-1]))
    pos2 = np.column_stack((pos, -pos))
    en2 = np.column_stack((en, en))
    en2[100:140, 1] = False  # a drive switched off and on again
    whole = RippleCanceller(2, gear_ratio=GEAR).process(cur2, pos2, en2)
    c = RippleCanceller(2, gear_ratio=GEAR)
    bounds = [0, *sorted(cuts), cur2.shape[0]]
    parts = [c.process(cur2[a:b], pos2[a:b], en2[a:b]) for a, b in itertools.pairwise(bounds)]
    np.testing.assert_array_equal(np.concatenate([p.current_a for p in parts]), whole.current_a)
    np.testing.assert_array_equal(np.concatenate([p.ripple_a for p in parts]), whole.ripple_a)


def test_wrapped_encoder_angle_gives_the_same_output() -> None:
    # a gear ratio that is not an integer: the rotor angle must be accumulated, not gear x angle
    cur, pos, en, _ = _drive(gear=13.2, speed_rad_s=5.0, seed=4)
    wrapped = np.mod(pos, 2.0 * math.pi)
    a = remove_ripple(cur, pos, en, gear_ratio=13.2)
    b = remove_ripple(cur, wrapped, en, gear_ratio=13.2)
    np.testing.assert_allclose(b.ripple_a, a.ripple_a, atol=1e-9)
    assert np.any(a.ripple_a != 0.0)


def test_disabled_samples_are_untouched_and_a_standstill_keeps_the_fit() -> None:
    cur, pos, en, _ = _drive(seed=5)
    pos[800:1200] = pos[800]  # standing still for 4 s
    en[1300:1400] = False
    c = RippleCanceller(1, gear_ratio=GEAR)
    out = c.process(cur[:1000, None], pos[:1000, None], en[:1000, None])
    before = c.coefficients_a().copy()
    c.process(cur[1000:1200, None], pos[1000:1200, None], en[1000:1200, None])
    np.testing.assert_array_equal(c.coefficients_a(), before)
    out = c.process(cur[1200:, None], pos[1200:, None], en[1200:, None])
    np.testing.assert_array_equal(out.current_a[100:200, 0], cur[1300:1400])
    assert np.all(out.ripple_a[100:200] == 0.0)


def test_bad_input_is_refused() -> None:
    with pytest.raises(ValueError, match="gear_ratio"):
        RippleCanceller(1, gear_ratio=0.0)
    with pytest.raises(ValueError, match="motors"):
        RippleCanceller(0, gear_ratio=GEAR)
    c = RippleCanceller(2, gear_ratio=GEAR)
    with pytest.raises(ValueError, match="shape"):
        c.process(np.zeros((5, 3)), np.zeros((5, 3)), np.ones((5, 3), dtype=bool))
    with pytest.raises(ValueError, match="shape"):
        c.process(np.zeros((5, 2)), np.zeros((4, 2)), np.ones((5, 2), dtype=bool))


@pytest.mark.parametrize("wrapped", [False, True])
def test_rewind_removes_the_whole_recording_fit_from_the_first_sample(wrapped: bool) -> None:
    current, pos, enabled, ripple = _drive(gear=66.5)
    if wrapped:  # an encoder that wraps at a turn, a gear ratio that is not whole
        pos = np.mod(pos, 2.0 * math.pi)
    canceller = RippleCanceller(1, gear_ratio=66.5)
    first = canceller.process(current[:, None], pos[:, None], enabled[:, None])
    fitted = first.ripple_a[-200:, 0]
    assert np.max(np.abs(fitted - ripple[-200:])) < 0.2 * 0.045
    assert np.all(first.ripple_a[:50, 0] == 0.0)  # online, the start is not yet known
    canceller.rewind()
    again = canceller.process(current[:300, None], pos[:300, None], enabled[:300, None])
    # the same rotor phase as on the first pass: the fit's ripple is removed from sample 0
    assert np.max(np.abs(again.ripple_a[:, 0] - ripple[:300])) < 0.2 * 0.045
