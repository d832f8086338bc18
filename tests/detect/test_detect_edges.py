"""Offline edge refinement (rimless.detect.edges): known answers, its limits and invariances."""

from __future__ import annotations

import numpy as np

from rimless.detect.edges import EDGE_WINDOW_S, refine_edges, snap_edges

_DEADBAND = 0.05  # rad/s, as ours' state machine


def _stance(n: int, start: int, stop: int) -> np.ndarray:
    z = np.zeros(n, dtype=np.uint8)
    z[start:stop] = 1
    return z


def test_a_liftoff_moves_to_the_last_loaded_sample_and_a_touchdown_to_the_first() -> None:
    residual = np.zeros(40)
    residual[8:20] = 0.5  # the current is off the air level from 8 to 22
    residual[20:23] = -0.5
    out = snap_edges(residual, _stance(40, 10, 20), threshold=0.1, window_samples=5)
    assert np.array_equal(out, _stance(40, 8, 23))


def test_a_touchdown_needs_a_push_above_the_air_level() -> None:
    """Before a touchdown only a residual above the level counts (the gravity torque of a
    landing foot opposes the motion); a dip below it does not move the touchdown."""
    residual = np.zeros(40)
    residual[7:10] = -0.5
    residual[10:20] = 1.0
    out = snap_edges(residual, _stance(40, 10, 20), threshold=0.1, window_samples=5)
    assert np.array_equal(out[:20], _stance(40, 10, 20)[:20])


def test_without_load_in_the_window_a_liftoff_moves_to_its_start_and_a_touchdown_stays() -> None:
    residual = np.zeros(60)
    residual[20:30] = 1.0  # the stance's load ends 5 samples before the published liftoff
    out = snap_edges(residual, _stance(60, 20, 40), threshold=0.1, window_samples=5)
    assert np.array_equal(out, _stance(60, 20, 35))
    flat = snap_edges(np.zeros(60), _stance(60, 20, 40), threshold=0.1, window_samples=5)
    assert np.array_equal(flat, _stance(60, 20, 35))


def test_a_window_stops_short_of_the_neighbouring_phase() -> None:
    """A liftoff's window ends before the next touchdown, so two stances are never merged;
    a touchdown's starts after the previous liftoff."""
    residual = np.ones(40)
    z = _stance(40, 10, 20) | _stance(40, 22, 30)
    out = snap_edges(residual, z, threshold=0.1, window_samples=5)
    assert out[21] == 0
    assert out[20] == 1
    assert np.array_equal(out[22:30], np.ones(8, dtype=np.uint8))


def test_a_stance_without_load_goes_and_an_air_phase_stays() -> None:
    """A three-sample stance without load is removed, and load in the air before it does not
    keep it; a three-sample air phase with load on both sides keeps one sample of air."""
    z = _stance(40, 10, 13)
    out = snap_edges(np.zeros(40), z, threshold=0.1, window_samples=5)
    assert not out.any()
    early = np.zeros(40)
    early[7] = 1.0
    out = snap_edges(early, z, threshold=0.1, window_samples=5)
    assert not out[8:].any()
    z = _stance(40, 5, 20) | _stance(40, 23, 35)
    out = snap_edges(np.ones(40), z, threshold=0.1, window_samples=5)
    assert out[22] == 0
    assert np.array_equal(out[5:22], np.ones(17, dtype=np.uint8))


def _wheel(seed: int, *, noise: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    # a wheel at 2 rad/s whose stances (40 samples in 60) end with a current that lags by
    # three samples; the published decision ends each stance at the load's end
    rng = np.random.default_rng(seed)
    n = 1200
    k = np.arange(n)
    phase = k % 60
    contact = (phase < 40).astype(np.uint8)
    current = np.where(phase < 40, 1.0 - phase / 20.0, 0.0)
    tail = (phase >= 40) & (phase < 43)
    current[tail] = -1.0 * 0.5 ** (phase[tail] - 39)
    current = 0.2 + current + rng.normal(0.0, noise, n)
    velocity = np.full(n, 2.0)
    return current, velocity, contact, np.ones(n, dtype=bool)


def test_refine_edges_follows_the_lagging_current_where_the_noise_allows() -> None:
    current, velocity, contact, enabled = _wheel(0, noise=0.01)
    out = refine_edges(
        current, velocity, contact, enabled, sample_rate_hz=100.0, deadband_rad_s=_DEADBAND
    )
    liftoffs = np.flatnonzero(np.diff(out.astype(int)) == -1) + 1
    assert liftoffs.size
    assert np.all(liftoffs % 60 > 40)  # held past the load's end while the current lags
    assert np.all(liftoffs % 60 <= 40 + round(EDGE_WINDOW_S * 100.0))
    noisy = _wheel(0, noise=0.5)
    kept = refine_edges(*noisy[:3], noisy[3], sample_rate_hz=100.0, deadband_rad_s=_DEADBAND)
    assert np.array_equal(kept, noisy[2])  # the threshold is not resolvable: nothing moves


def test_refine_edges_is_invariant_to_scale_offset_and_direction() -> None:
    current, velocity, contact, enabled = _wheel(1, noise=0.02)
    base = refine_edges(
        current, velocity, contact, enabled, sample_rate_hz=100.0, deadband_rad_s=_DEADBAND
    )
    assert not np.array_equal(base, contact)
    scaled = refine_edges(
        0.125 * current - 0.0625,
        velocity,
        contact,
        enabled,
        sample_rate_hz=100.0,
        deadband_rad_s=_DEADBAND,
    )
    assert np.array_equal(scaled, base)
    reverse = refine_edges(
        -current, -velocity, contact, enabled, sample_rate_hz=100.0, deadband_rad_s=_DEADBAND
    )
    assert np.array_equal(reverse, base)


def test_refine_edges_keeps_disabled_samples_and_short_sequences() -> None:
    current, velocity, contact, enabled = _wheel(2, noise=0.01)
    enabled = enabled.copy()
    enabled[400:500] = False
    out = refine_edges(
        current, velocity, contact, enabled, sample_rate_hz=100.0, deadband_rad_s=_DEADBAND
    )
    assert np.array_equal(out[400:500], contact[400:500])
    short = refine_edges(
        current[:30],
        velocity[:30],
        contact[:30],
        enabled[:30],
        sample_rate_hz=100.0,
        deadband_rad_s=_DEADBAND,
    )
    assert np.array_equal(short, contact[:30])
