"""The warm-up of ``ours`` (:mod:`rimless.detect.warmup`): its flat-air test's parts."""

from __future__ import annotations

import numpy as np
import pytest

from rimless.detect import warmup
from rimless.detect.ours import K_SIGMA
from rimless.detect.warmup import WarmUp, after_a_liftoff, flat_fit


@pytest.mark.parametrize("median", [warmup.FLAT_MEDIAN_SAMPLES, 1])
def test_flat_fit_survives_an_isolated_spike(median: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """The warm-up's flat-air test on a stretch of air (30 samples of noise around 0.05 A)
    with one sensor spike of 0.5 A in it: it is the air, at its level. A gravity curve turning
    through the stretch is not flat, with the median as without it. With the running median
    turned off, the spike alone made the stretch fail the test."""
    monkeypatch.setattr(warmup, "FLAT_MEDIAN_SAMPLES", median)
    rng = np.random.default_rng(4)
    ang = np.linspace(0.0, 0.5, 30)
    air = 0.05 + rng.normal(0.0, 0.01, ang.size)
    spiked = air.copy()
    spiked[15] += 0.5
    curve = 0.05 + 0.5 * np.sin(np.linspace(0.2, -0.6, ang.size)) + rng.normal(0.0, 0.01, 30)

    def level(win: np.ndarray) -> float | None:
        fit = flat_fit(ang, win, 0.01, 0.5, 0.25, k_sigma=K_SIGMA)
        return None if fit is None else fit[0]

    assert level(air) == pytest.approx(0.05, abs=0.01)
    assert level(curve) is None
    if median > 1:
        assert level(spiked) == pytest.approx(0.05, abs=0.01)
    else:
        assert level(spiked) is None


def test_after_a_liftoff_takes_only_the_upward_step_out_of_a_stance() -> None:
    """The warm-up's flat-air test takes a flat stretch significantly below zero (a sensor
    offset of -40 mA below the friction current, current gain 0.1) as the air only where the
    current before it held a stance's negative end lower than it by more than the band: the
    upward step of a liftoff. A flat stretch the current descended into (a stance's flat
    negative end) is not, nor one whose lower current came before a contact curve's positive
    part (the start-up's transient, an earlier stance)."""
    rng = np.random.default_rng(7)
    sigma, band, ell = 0.01, 0.03, 13
    floor = -0.045  # the stretch's level, -0.04, less K_SIGMA standard errors

    def after(before: np.ndarray) -> bool:
        noisy = before + rng.normal(0.0, sigma, before.size)
        return after_a_liftoff(noisy, ell, floor, sigma, band, k_sigma=K_SIGMA)

    negative_end = np.full(60, -0.1)
    descent = np.linspace(0.2, -0.04, 60)
    assert after(np.concatenate([descent, negative_end]))
    assert not after(descent)  # no lower current: a stance's negative end itself
    assert not after(np.concatenate([negative_end, descent]))  # a positive part since
    assert not after(np.full(60, -0.06))  # lower, but by less than the band


def _warm_up(
    current: np.ndarray, *, speed_rad_s: float | np.ndarray, sigma: float
) -> tuple[WarmUp, list[int], list[float], list[int]]:
    # wheels of three spokes at 100 Hz, current (samples, wheels), turning at `speed_rad_s`
    # (or at its value of each sample), through WarmUp.step until every warm-up has ended: the
    # warm-up, the wheels it reported ended at a flat stretch, the air levels it set and the
    # sample each warm-up ended at
    speeds = np.broadcast_to(np.asarray(speed_rad_s, dtype=np.float64), current.shape[:1])
    wheels = current.shape[1]
    wu = WarmUp(
        wheels,
        spoke_count=3,
        delta_s=0.01,
        negative_samples=3,
        k_sigma=K_SIGMA,
        band_fraction=0.25,
        amplitude_quantile=0.9,
    )
    air_level, amplitude = [0.0] * wheels, [0.0] * wheels
    flat: list[int] = []
    ended = [-1] * wheels
    for k, row in enumerate(current.tolist()):
        dphi = float(speeds[k]) * 0.01 if k else 0.0
        flat += wu.step(
            row,
            [True] * wheels,
            [sigma] * wheels,
            [dphi] * wheels,
            direction=[1.0] * wheels,
            started=[True] * wheels,
            air_level=air_level,
            amplitude=amplitude,
        )
        ended = [k if e < 0 and not w else e for e, w in zip(ended, wu.warm, strict=True)]
        if not wu.active:
            return wu, flat, air_level, ended
    raise AssertionError("the warm-up did not end")


def _on_the_ground(rng: np.random.Generator, samples: int) -> np.ndarray:
    # a wheel that stays on the ground at 2 rad/s (a synchronous gait's gravity current, a
    # sawtooth over each spoke period) and noise
    psi = (2.0 * 0.01 * np.arange(samples)) % (2.0 * np.pi / 3.0) - np.pi / 3.0
    return 0.05 - 0.5 * np.sin(psi) + rng.normal(0.0, 0.005, samples)


def test_warm_up_of_a_free_wheel_ends_early_in_the_air_at_its_level() -> None:
    """A wheel spinning free (friction current 0.05 A and noise) beside one on the ground:
    flat against the other wheel's contact curve (the same drive on every wheel), its warm-up
    ends at a flat stretch well before one spoke period (2.09 rad, 105 samples at 2 rad/s), in
    the air, with the air level at the current's mean. The other's runs the period and ends
    in contact."""
    rng = np.random.default_rng(3)
    free = 0.05 + rng.normal(0.0, 0.005, 400)
    wu, flat, air_level, ended = _warm_up(
        np.column_stack([free, _on_the_ground(rng, 400)]), speed_rad_s=2.0, sigma=0.005
    )
    assert flat == [0]
    assert ended[0] < 80
    assert 104 <= ended[1] <= 106
    assert wu.z == [0, 1]
    assert air_level[0] == pytest.approx(0.05, abs=0.003)


def test_warm_up_of_wheels_on_the_ground_ends_after_one_spoke_period_in_contact() -> None:
    """Wheels that stay on the ground have no flat stretch: their warm-ups run one spoke
    period turned and end in contact, the air level at the period's median."""
    rng = np.random.default_rng(5)
    current = np.column_stack([_on_the_ground(rng, 400), _on_the_ground(rng, 400)])
    wu, flat, air_level, ended = _warm_up(current, speed_rad_s=2.0, sigma=0.005)
    assert flat == []
    assert all(104 <= k <= 106 for k in ended)
    assert wu.z == [1, 1]
    for i, k in enumerate(ended):
        assert air_level[i] == pytest.approx(float(np.median(current[: k + 1, i])), abs=0.05)


def test_warm_up_takes_the_air_level_from_the_samples_that_turned() -> None:
    """Drives enabled on a lifted rover that stands for 3 s before the operator drives it: the
    current at rest is the sensor's offset (-0.05 A), turning it is the offset plus the friction
    current (+0.03 A). The warm-up's air level is the turning wheel's; over every enabled
    sample it was near the median of the two, and the whole air read as contact above the band
    (the devloop's ``operator`` suite, ``docs/detection-log.md``, 2026-12-25, 08:18 UTC)."""
    rng = np.random.default_rng(7)
    rest, moving = 300, 400
    speed = np.concatenate([np.zeros(rest), np.full(moving, 1.3)])
    level = np.concatenate([np.full(rest, -0.05), np.full(moving, 0.03)])
    current = np.column_stack([level + rng.normal(0.0, 0.01, speed.size) for _ in range(2)])
    wu, _, air_level, ended = _warm_up(current, speed_rad_s=speed, sigma=0.01)
    assert all(rest < k for k in ended)
    assert air_level == pytest.approx([0.03, 0.03], abs=0.005)
    assert wu.z == [0, 0]  # (air: no structure at all after half a spoke period turned)
