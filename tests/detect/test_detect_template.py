"""Template classification (rimless.detect.template): contact bins, air levels, smoothing."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.signal import savgol_filter

from rimless.detect.phasemap import BINS
from rimless.detect.template import (
    QUIET_CONTRAST,
    QUIET_NOISE,
    classify_template,
    flat_level,
    flat_level_near,
    grow_into_loud_air,
    longest_flat_run,
    low_flat_level,
    quiet_flat_run_level,
    run_descends,
    smooth_template,
)


def test_classify_template_known_answer() -> None:
    # air 0, touchdown step to +1, smooth fall through 0 to -0.6, liftoff step back to 0
    air = np.zeros(30)
    stance = np.linspace(1.0, -0.6, 33)  # passes 0 between bins 20 and 21 of the stance
    t = np.concatenate([air, stance, np.zeros(33)])
    th = np.full(t.size, 0.1)
    lab = classify_template(t, th, crossing_scale_bins=40.0, dip_scale_bins=40.0)
    expect = np.concatenate([np.zeros(30), np.ones(33), np.zeros(33)]).astype(np.uint8)
    np.testing.assert_array_equal(lab, expect)
    # reversed rotation: the same curve read backwards enters the band from below and leaves
    # it above, so the crossing is an air gap; the caller reverses (PhaseMap does)
    back = classify_template(t[::-1], th, crossing_scale_bins=40.0, dip_scale_bins=40.0)[::-1]
    assert back[30:63].sum() < 33
    # a flat template is air; an isolated outlier bin is not a stance
    flat = np.zeros(96)
    flat[40] = 5.0
    np.testing.assert_array_equal(
        classify_template(flat, th, crossing_scale_bins=40.0, dip_scale_bins=40.0), 0
    )


def test_classify_template_shallow_negative_end() -> None:
    # the stance's negative end is within the band (noise, or load taken over by the other
    # wheels): the band run after the positive lobe is entered and left above; the stance goes
    # on while the template is below the air level and ends at the step back up to it
    # (the gravity torque of the body falling forward grows towards liftoff: a descent)
    t = np.concatenate([np.zeros(30), np.full(20, 1.0), np.linspace(0.05, -0.05, 6)])
    t = np.concatenate([t, np.linspace(-0.05, -0.09, 14), np.zeros(26)])  # stance: bins 30..69
    th = np.full(t.size, 0.1)
    lab = classify_template(
        t, th, crossing_scale_bins=1e3, dip_scale_bins=1e3
    )  # every band run is "short"
    expect = np.zeros(t.size, dtype=np.uint8)
    expect[30:70] = 1
    np.testing.assert_array_equal(lab, expect)
    # a flat stretch below the air level is no negative end: the air, with the level a little
    # high (e.g. after the impact peak of a fast synchronous gait)
    flat = np.concatenate([np.zeros(30), np.full(20, 1.0), np.full(40, -0.05), np.zeros(6)])
    lab = classify_template(flat, th, crossing_scale_bins=1.0, dip_scale_bins=1.0)
    expect = np.zeros(flat.size, dtype=np.uint8)
    expect[30:50] = 1
    np.testing.assert_array_equal(lab, expect)
    # without the fall below the air level (a dip between two lobes): the short-run rule
    dip = np.concatenate([np.zeros(30), np.full(20, 1.0), np.full(6, 0.05), np.full(20, 1.0)])
    dip = np.concatenate([dip, np.zeros(20)])
    lab = classify_template(
        dip, np.full(dip.size, 0.1), crossing_scale_bins=1e3, dip_scale_bins=1e3
    )
    np.testing.assert_array_equal(lab[30:76], 1)


def test_classify_template_same_side_dip_needs_no_margin() -> None:
    # a stay in the band entered and left above, longer than the band's crossing angle (dip
    # scale) but within the margin of a crossing: the air between a load release and the next
    # touchdown (after the impact peak of a fast synchronous gait), not a contact dip
    t = np.concatenate([np.zeros(30), np.full(20, 1.0), np.full(12, 0.02), np.full(20, 1.0)])
    t = np.concatenate([t, np.zeros(14)])
    th = np.full(t.size, 0.1)
    lab = classify_template(t, th, crossing_scale_bins=300.0, dip_scale_bins=100.0)
    np.testing.assert_array_equal(lab[50:62], 0)
    # the same stay within the dip scale is a contact dip
    lab = classify_template(t, th, crossing_scale_bins=300.0, dip_scale_bins=130.0)
    np.testing.assert_array_equal(lab[30:82], 1)
    # and a crossing from above to below keeps the margin
    cross = np.concatenate([np.zeros(30), np.full(20, 1.0), np.full(12, 0.02), np.full(20, -1.0)])
    cross = np.concatenate([cross, np.zeros(14)])
    lab = classify_template(cross, th, crossing_scale_bins=300.0, dip_scale_bins=100.0)
    np.testing.assert_array_equal(lab[30:82], 1)


def test_smooth_template_adapts_to_the_noise() -> None:
    from scipy.signal import savgol_coeffs

    bins = np.arange(BINS)
    bump = np.where((bins >= 30) & (bins < 60), np.sin((bins - 30) * math.pi / 30), 0.0)
    # a clean template: the [1, 2, 1] / 4 smoothing and its noise factor sqrt(6) / 4
    t, factor, window = smooth_template(bump, np.full(BINS, 1e-3))
    assert window == 3
    assert factor == math.sqrt(6.0) / 4.0
    np.testing.assert_allclose(t, (np.roll(bump, 1) + 2 * bump + np.roll(bump, -1)) / 4)
    # standard errors comparable with the bump: a wider window, whose noise band is within
    # the allowed fraction of the structure (or the widest window)
    rng = np.random.default_rng(3)
    noisy = bump + rng.normal(0.0, 0.1, BINS)
    t, factor, window = smooth_template(noisy, np.full(BINS, 0.1))
    assert factor < math.sqrt(6.0) / 4.0
    assert any(
        math.isclose(factor, float(np.sqrt(np.sum(savgol_coeffs(w, 2) ** 2))))
        for w in (5, 9, 17, 33)
    )
    assert math.isclose(factor, float(np.sqrt(np.sum(savgol_coeffs(window, 2) ** 2))))
    assert np.abs(t - bump).max() < np.abs(noisy - bump).max()
    # a quadratic is kept exactly away from the wrap (order-2 Savitzky-Golay)
    quad = 1e-3 * (bins - 48.0) ** 2
    t, _, _ = smooth_template(quad, np.full(BINS, 10.0))
    np.testing.assert_allclose(t[20:76], quad[20:76], atol=1e-12)
    # a constant is a constant, whatever the smoothing
    t, _, _ = smooth_template(np.full(BINS, 0.7), np.full(BINS, 5.0))
    np.testing.assert_allclose(t, 0.7)


def test_flat_level_finds_the_air() -> None:
    # air at 0.3 for 50 bins, then a stance above it: the longest flat stretch is the air
    rng = np.random.default_rng(7)
    stance = 0.3 + np.sin(np.linspace(0.0, math.pi, 46)) * 1.0
    t = np.concatenate([np.full(50, 0.3), stance]) + rng.normal(0.0, 0.01, 96)
    th = np.full(96, 0.05)
    level = flat_level(t, th, min_bins=10.0)
    assert level is not None
    assert abs(level - 0.3) < 0.01
    # a curve that is never flat for longer than min_bins: no air (synchronous gait)
    ramp = np.linspace(1.0, -1.0, 96)
    assert flat_level(ramp, th, min_bins=10.0) is None


def test_run_descends_in_the_order_of_rotation() -> None:
    frac = (np.arange(BINS) + 0.5) / BINS
    falling = 1.0 - frac
    run = np.arange(30, 60)
    # its first and last thirds (bins 30-39 and 50-59) are 20 bins apart: 20 / 96 lower
    drop = 20 / BINS
    assert run_descends(falling, run, by=0.9 * drop, forward=True)
    assert not run_descends(falling, run, by=1.1 * drop, forward=True)
    # the same bins visited the other way rise: not a descent, however steep
    assert not run_descends(falling, run, by=0.0, forward=False)
    assert run_descends(falling[::-1], run, by=0.9 * drop, forward=False)
    # a run across the wrap, in increasing circular order
    wrapped = np.arange(80, 110) % BINS
    t = np.roll(falling, 50)  # falls from bin 50 to bin 49, through the wrap
    assert run_descends(t, wrapped, by=0.9 * drop, forward=True)
    assert not run_descends(t, wrapped, by=0.0, forward=False)


def test_low_flat_level_air_rising_into_a_touchdown_that_ramps_in() -> None:
    # a stance (positive bump) on the first half of the period; the air at 0.05 on the rest,
    # whose last fifth rises within the band into the next touchdown, whose load ramps in (a
    # tripod taking the load over from the other group): the thirds of the flat bottom are
    # 0.03 apart, more than half the band, but it rises, so it is still the air
    frac = (np.arange(BINS) + 0.5) / BINS
    t = np.where(frac < 0.5, np.sin(np.pi * frac / 0.5), 0.0)
    t = np.where(frac > 0.8, 0.06 * (frac - 0.8) / 0.2, t) + 0.05
    th = np.full(BINS, 0.05)
    got = low_flat_level(t, th, min_bins=0.25 * BINS)
    assert got is not None
    assert abs(got - 0.05) < 1e-12
    # turning the other way the wheel meets the same bins in the reverse order
    back = t[::-1].copy()
    assert low_flat_level(back, th, min_bins=0.25 * BINS, forward=False) == got
    # but read forwards that bottom descends: a gravity curve's tail, not the air
    assert low_flat_level(back, th, min_bins=0.25 * BINS, forward=True) is None


def test_flat_level_near() -> None:
    frac = (np.arange(BINS) + 0.5) / BINS
    th = np.full(BINS, 0.05)
    # nearly always in contact: a bump, short air phases at 0.02 (a sixth of the period each,
    # one across the wrap), and a stance that crosses the level as a ramp
    air = (np.abs(frac - 0.5) < 1 / 12) | (frac > 1 - 1 / 24) | (frac < 1 / 24)
    t = np.where(air, 0.02, 0.6 * np.sin(np.pi * (frac % 0.5) / 0.5))
    got = flat_level_near(t, th, level=0.0, min_bins=BINS / 8)
    assert got is not None
    assert abs(got - 0.02) < 1e-12
    assert flat_level_near(t, th, level=0.0, min_bins=BINS / 5) is None  # shorter than that
    assert flat_level_near(t, th, level=0.3, min_bins=BINS / 8) is None  # only crossed there
    # a ramp through the level over a third of the period is not flat
    ramp = 0.3 - 0.6 * frac
    assert flat_level_near(ramp, np.full(BINS, 0.1), level=0.0, min_bins=BINS / 8) is None
    # everything within the band: no run to tell (the whole template is one level)
    assert flat_level_near(np.zeros(BINS), th, level=0.0, min_bins=BINS / 8) is None


def test_classify_template_slow_crossing_ramp_is_contact() -> None:
    # a stance whose load the other wheels share crosses the band from above to below slowly:
    # a ramp through it, longer than the crossing scale, is still the gravity curve (contact);
    # a run as long with a plateau at the air level in it (a liftoff, the air, then a load that
    # drives the wheel) is not
    th = np.full(96, 0.1)
    ramp = np.concatenate([np.zeros(20), np.full(10, 1.0), np.linspace(0.2, -0.2, 40)])
    ramp = np.concatenate([ramp, np.full(10, -1.0), np.zeros(16)])
    lab = classify_template(ramp, th, crossing_scale_bins=100.0, dip_scale_bins=100.0)
    np.testing.assert_array_equal(lab[20:80], 1)
    np.testing.assert_array_equal(lab[:20], 0)
    plateau = np.concatenate([np.zeros(20), np.full(10, 1.0), np.full(40, 0.01)])
    plateau = np.concatenate([plateau, np.full(10, -1.0), np.zeros(16)])
    lab = classify_template(plateau, th, crossing_scale_bins=100.0, dip_scale_bins=100.0)
    np.testing.assert_array_equal(lab[30:70], 0)


def test_classify_template_spoke_transfer_is_contact() -> None:
    # a synchronous stance: the negative end steps up to the next stance's positive lobe
    # through the band within a step's width (the next foot lands as the last leaves):
    # contact throughout; the same step with a stay at the air level longer than a step is a
    # liftoff, the air and a touchdown
    th = np.full(96, 0.1)
    for gap, contact in ((2, True), (10, False)):
        t = np.concatenate([np.linspace(1.0, -0.8, 96 - gap), np.zeros(gap)])
        lab = classify_template(
            t, th, crossing_scale_bins=300.0, dip_scale_bins=100.0, transfer_bins=3.0
        )
        np.testing.assert_array_equal(lab[96 - gap :], 1 if contact else 0)
        assert lab[: 96 - gap - 5].all()


def test_classify_template_negative_end_then_the_air_level() -> None:
    # a stance's shallow negative end that does not descend (at gain 0.1 the descent is lost
    # in the noise), followed by the air level for longer than it: the return to the level
    # shows the level is right, so the stretch below it is the stance's end, not the air
    t = np.concatenate([np.full(20, 1.0), np.full(15, -0.06), np.zeros(61)])
    th = np.full(t.size, 0.1)
    lab = classify_template(t, th, crossing_scale_bins=1.0, dip_scale_bins=1.0)
    np.testing.assert_array_equal(lab[:35], 1)
    np.testing.assert_array_equal(lab[36:], 0)
    # a dip of a fifth of the band (the air's ripple after a smoothed bump, a wheel held at a
    # fixed height) is not a negative end: the air
    shallow = np.concatenate([np.full(20, 1.0), np.full(25, -0.02), np.zeros(51)])
    lab = classify_template(shallow, th, crossing_scale_bins=1.0, dip_scale_bins=1.0)
    np.testing.assert_array_equal(lab[21:], 0)


def test_smooth_template_windows_are_scipys_savgol_filter_bit_for_bit() -> None:
    # the wider smoothings are Savitzky-Golay of order 2 in wrap mode, exactly as
    # scipy.signal.savgol_filter computes them (the coefficients cached per window)
    rng = np.random.default_rng(3)
    bump = np.sin(np.linspace(0.0, 2.0 * math.pi, BINS, endpoint=False))
    seen = set()
    for noise in np.geomspace(1e-3, 10.0, 40):
        mean = bump + rng.normal(0.0, noise, BINS)
        t, _, window = smooth_template(mean, np.full(BINS, noise))
        seen.add(window)
        if window > 3:
            np.testing.assert_array_equal(t, savgol_filter(mean, window, 2, mode="wrap"))
    # (5 is never chosen at 96 bins: its noise factor, 0.70, is above [1, 2, 1] / 4's 0.61)
    assert {9, 17, 33} <= seen


def test_run_descends_throughout_asks_both_halves_to_fall() -> None:
    frac = (np.arange(BINS) + 0.5) / BINS
    run = np.arange(30, 60)
    drop = 20 / BINS  # the straight ramp's first and last thirds, 20 bins apart
    falling = 1.0 - frac
    # a straight ramp falls all along: a descent either way
    assert run_descends(falling, run, by=0.9 * drop, forward=True, throughout=True)
    assert not run_descends(falling, run, by=1.1 * drop, forward=True, throughout=True)
    # a flat bottom whose first bins fall (liftoffs spread over the angle): its first third is
    # above its last, but its middle third is as low as its last
    smeared = np.where(frac < 35 / BINS, (35 - np.arange(BINS)) * 0.01, 0.0)
    smeared = np.clip(smeared, 0.0, None)
    assert run_descends(smeared, run, by=0.01, forward=True)
    assert not run_descends(smeared, run, by=0.01, forward=True, throughout=True)


def test_low_flat_level_throughout_keeps_air_that_falls_at_its_start() -> None:
    # a stance on the first half of the period, the air at 0.05 on the rest, whose first bins
    # still fall from the stance's end (within the band of 0.05): by first and last thirds a
    # descent, but its middle is as low as its end, so with `throughout` it is the air
    frac = (np.arange(BINS) + 0.5) / BINS
    t = np.where(frac < 0.5, np.sin(np.pi * frac / 0.5), 0.0)
    t = np.where((frac >= 0.5) & (frac < 0.65), 0.08 * (0.65 - frac) / 0.15, t) + 0.05
    th = np.full(BINS, 0.05)
    assert low_flat_level(t, th, min_bins=0.25 * BINS) is None
    got = low_flat_level(t, th, min_bins=0.25 * BINS, throughout=True)
    assert got is not None
    assert abs(got - 0.05) < 1e-12
    # the tail of a gravity curve falls all along the bottom: a ramp with `throughout` too
    ramp = np.where(frac < 0.5, np.sin(np.pi * frac / 0.5), 0.1 * (1.0 - frac) / 0.5)
    assert low_flat_level(ramp, th, min_bins=0.25 * BINS) is None
    assert low_flat_level(ramp, th, min_bins=0.25 * BINS, throughout=True) is None


def test_quiet_flat_run_level_finds_the_air_above_a_braking_stance() -> None:
    # rough ground: the stance brakes the wheel (its current below the air throughout) and
    # varies from stance to stance; the air, 0.05 on the last 40 % of the period, is friction
    # and sensor noise, the same at every visit
    frac = (np.arange(BINS) + 0.5) / BINS
    t = np.where(frac < 0.6, 0.05 - 0.5 * np.sin(np.pi * frac / 0.6), 0.05)
    th = np.full(BINS, 0.05)
    run = longest_flat_run(t, th)
    spread = np.where(frac < 0.6, 0.2, 0.02)
    got = quiet_flat_run_level(t, th, run, spread, min_bins=0.25 * BINS, noise=0.02)
    assert got is not None
    assert abs(got - 0.05) < 1e-12
    # a stance as regular as the air (flat ground), or the sensor noise burying the load's
    # variation (the other bins' spread within QUIET_NOISE of it): no contrast, no level
    even = np.full(BINS, 0.02)
    assert quiet_flat_run_level(t, th, run, even, min_bins=0.25 * BINS, noise=0.02) is None
    loud = spread.copy()
    loud[frac >= 0.6] = 0.15
    assert quiet_flat_run_level(t, th, run, loud, min_bins=0.25 * BINS, noise=0.02) is None
    assert quiet_flat_run_level(t, th, run, spread, min_bins=0.25 * BINS, noise=0.15) is None
    # shorter than asked for
    assert quiet_flat_run_level(t, th, run, spread, min_bins=0.5 * BINS, noise=0.02) is None
    # a stretch that descends in the order of rotation is a gravity tail, however quiet
    tail = np.where(frac >= 0.6, 0.05 - 0.1 * (frac - 0.6) / 0.4, t)
    tail_run = longest_flat_run(tail, th)
    assert tail_run.size > 0.25 * BINS
    assert (
        quiet_flat_run_level(tail, th, tail_run, spread, min_bins=0.25 * BINS, noise=0.02) is None
    )
    # the whole circle one level: no run to tell
    flat = np.zeros(BINS)
    whole = longest_flat_run(flat, th)
    assert quiet_flat_run_level(flat, th, whole, spread, min_bins=0.25 * BINS, noise=0.02) is None


def test_grow_into_loud_air_takes_the_varying_edges_of_a_stance() -> None:
    # a stance on bins 30-59; the air's spread over the visits at the sensor noise (0.02),
    # except where a liftoff's angle varies from stride to stride (bins 60-64, loud) and at a
    # loud bin inside the air that no stance touches (bin 80)
    labels = np.zeros(BINS, dtype=np.uint8)
    labels[30:60] = 1
    spread = np.full(BINS, 0.02)
    spread[30:60] = 0.3
    spread[60:65] = 0.15
    spread[80] = 0.15
    got = grow_into_loud_air(labels, spread, noise=0.02)
    expect = labels.copy()
    expect[60:65] = 1
    np.testing.assert_array_equal(got, expect)
    assert labels[60:65].sum() == 0  # (the input is not changed)
    # across the wrap as well
    rolled = grow_into_loud_air(np.roll(labels, 40), np.roll(spread, 40), noise=0.02)
    np.testing.assert_array_equal(rolled, np.roll(expect, 40))
    # a grown stretch no longer than min_bins (a sharp step's bin, which the samples fill on
    # one side or the other from visit to visit) is undone
    np.testing.assert_array_equal(
        grow_into_loud_air(labels, spread, noise=0.02, min_bins=4), expect
    )
    np.testing.assert_array_equal(
        grow_into_loud_air(labels, spread, noise=0.02, min_bins=5), labels
    )
    wrapped = grow_into_loud_air(np.roll(labels, 40), np.roll(spread, 40), noise=0.02, min_bins=5)
    np.testing.assert_array_equal(wrapped, np.roll(labels, 40))
    # a wheel whose air varies from visit to visit throughout (it hops: the air's own spread
    # above QUIET_NOISE deviations), or whose sensor noise is as large as the edges' spread:
    # nothing grows
    hopping = np.where(labels == 1, 0.3, 0.06)
    hopping[60:65] = 0.2
    np.testing.assert_array_equal(grow_into_loud_air(labels, hopping, noise=0.02), labels)
    np.testing.assert_array_equal(grow_into_loud_air(labels, spread, noise=0.1), labels)
    # all air or all contact: as it is
    np.testing.assert_array_equal(grow_into_loud_air(labels * 0, spread, noise=0.02), 0)
    np.testing.assert_array_equal(grow_into_loud_air(labels * 0 + 1, spread, noise=0.02), 1)


def _grow_oracle(labels: np.ndarray, spread: np.ndarray, noise: float, min_bins: float) -> Any:
    # grow_into_loud_air, literally: grow one bin at a time into loud air touching contact,
    # then undo every grown stretch no longer than min_bins (walking the circle bin by bin)
    out = [int(v) for v in labels]
    b = len(out)
    air = [v == 0 for v in out]
    if all(air) or not any(air):
        return np.array(out, dtype=np.uint8)
    ref = float(np.median([spread[k] for k in range(b) if air[k]]))
    if ref > QUIET_NOISE * noise:
        return np.array(out, dtype=np.uint8)
    loud = [
        air[k] and spread[k] > QUIET_CONTRAST * ref and spread[k] > QUIET_NOISE * noise
        for k in range(b)
    ]
    changed = True
    while changed:
        changed = False
        for k in range(b):
            if loud[k] and out[k] == 0 and (out[k - 1] == 1 or out[(k + 1) % b] == 1):
                out[k] = 1
                changed = True
    grown = [air[k] and out[k] == 1 for k in range(b)]
    for k in range(b):
        if grown[k] and not grown[k - 1]:  # a stretch starts here
            n = 0
            while grown[(k + n) % b] and n < b:
                n += 1
            if n <= min_bins:
                for j in range(n):
                    out[(k + j) % b] = 0
    return np.array(out, dtype=np.uint8)


@settings(max_examples=200, deadline=None)
@given(
    labels=st.lists(st.integers(0, 1), min_size=8, max_size=40),
    levels=st.lists(
        st.sampled_from([0.01, 0.01, 0.02, 0.02, 0.05, 0.1, 0.3]), min_size=40, max_size=40
    ),
    min_bins=st.sampled_from([0.0, 1.0, 1.5, 3.0]),
)
def test_grow_into_loud_air_equals_a_literal_growth(
    labels: list[int], levels: list[float], min_bins: float
) -> None:
    lab = np.array(labels, dtype=np.uint8)
    spread = np.array(levels[: lab.size])
    got = grow_into_loud_air(lab, spread, noise=0.02, min_bins=min_bins)
    np.testing.assert_array_equal(got, _grow_oracle(lab, spread, 0.02, min_bins))
