"""The gait-phase map of ``ours``: learnt transitions, fit test, memory."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rimless.detect import phasemap
from rimless.detect.phasemap import BINS, PhaseMap, hold_air_phase
from rimless.detect.template import flat_level, low_flat_level

N = 3
PERIOD = 2.0 * math.pi / N
DT = 0.01


def _gait(cycles: int, samples_per_cycle: int, noise: float, seed: int) -> tuple[np.ndarray, ...]:
    # one wheel turning at constant speed; contact from 15 % to 65 % of each spoke period
    # (touchdown: step to +A, then a fall to -0.6 A; liftoff: step back to the air level)
    rng = np.random.default_rng(seed)
    k = np.arange(cycles * samples_per_cycle)
    pos = (k + 0.5) * PERIOD / samples_per_cycle + 0.3  # an arbitrary encoder offset
    frac = np.mod(pos, PERIOD) / PERIOD
    z = ((frac >= 0.15) & (frac < 0.65)).astype(np.uint8)
    curve = np.where(z == 1, 1.0 - 1.6 * (frac - 0.15) / 0.5, 0.0)
    cur = 0.2 + curve + rng.normal(0.0, noise, k.size)
    return pos, z, cur


def _run(
    pm: PhaseMap, pos: np.ndarray, cur: np.ndarray, sigma: float, *, level: float = 0.2
) -> tuple[np.ndarray, ...]:
    lab = np.zeros(pos.size, dtype=np.uint8)
    dec = np.zeros(pos.size, dtype=bool)
    rel = np.zeros(pos.size, dtype=bool)
    for i in range(pos.size):
        _run_step(pm, pos, cur, i, sigma=sigma, level=level)
        a, b = pm.predict()
        lab[i], dec[i], rel[i] = a[0], b[0], pm.reliable[0]
    return lab, dec, rel


def _run_step(
    pm: PhaseMap, pos: np.ndarray, cur: np.ndarray, i: int, *, sigma: float, level: float = 0.2
) -> None:
    # sample i of one wheel turning forwards: contact amplitude 1, the air level `level`
    one = np.ones(1)
    dphi = abs(pos[i] - pos[i - 1]) if i else 0.0
    pm.step(
        pos[i : i + 1],
        np.array([dphi]),
        one,
        cur[i : i + 1],
        np.array([sigma]),
        one,
        np.array([level]),
        np.ones(1, dtype=bool),
        np.ones(1, dtype=bool),
    )


def test_phase_map_predicts_learnt_transitions() -> None:
    # 96 samples per spoke period = one bin per sample: after a few cycles the transitions are
    # predicted at the learnt angles (within a sample), decisively, before the current shows them
    spc = BINS
    pos, z, cur = _gait(8, spc, noise=0.05, seed=1)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    lab, dec, rel = _run(pm, pos, cur, sigma=0.05)
    late = slice(4 * spc, None)
    assert rel[late].all()
    assert dec[late].all()
    errors = np.flatnonzero(lab[late] != z[late])
    # only at the transitions, at most one sample each
    edges = np.flatnonzero(np.diff(z[late].astype(int)) != 0) + 1
    for e in errors:
        assert np.min(np.abs(edges - e)) <= 1
    assert errors.size <= edges.size


def test_phase_map_fit_band_does_not_narrow_with_the_smoothing() -> None:
    # noise as large as half the contact amplitude (current gain 0.1): the classification
    # smooths the template over a wider window, which narrows its noise band; the fit test keeps
    # the band of the [1, 2, 1] / 4 smoothing (else it alarms on the noise smoothed away)
    spc = BINS
    pos, _, cur = _gait(12, spc, noise=0.5, seed=11)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    _run(pm, pos, cur, sigma=0.5)
    classify_band = np.array(pm._th[0])
    fit_band = np.array(pm._th_fit[0])
    floor = 0.1  # MAP_BAND_FRACTION x the contact amplitude 1
    assert (classify_band > floor).any()  # the noise band, not the floor, sets it here
    assert np.all(fit_band >= classify_band)
    assert np.any(fit_band > 1.5 * classify_band)


def test_phase_map_never_learnt_has_no_weight() -> None:
    pm = PhaseMap(2, N, crossing_margin=3.0)
    assert not pm.reliable.any()
    _, dec = pm.predict()
    assert not dec.any()
    # less than one visit of every bin: still not used
    pos, _, cur = _gait(1, BINS, noise=0.05, seed=2)
    pm1 = PhaseMap(1, N, crossing_margin=3.0)
    _, dec1, rel1 = _run(pm1, pos[: BINS // 2], cur[: BINS // 2], sigma=0.05)
    assert not rel1.any()
    assert not dec1.any()


def _lifted_gait(cycles: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, int]:
    # the gait (96 samples per spoke period), and the same with the wheel lifted after 5
    # periods (current at the air level); the lift's sample index last
    pos, z, cur = _gait(cycles, BINS, noise=0.02, seed=3)
    k = 5 * BINS
    lifted = cur.copy()
    lifted[k:] = 0.2 + np.random.default_rng(4).normal(0.0, 0.02, lifted.size - k)
    return pos, z, cur, lifted, k


def test_phase_map_lifted_wheel_alarms() -> None:
    # the map has learnt a stance; the wheel is lifted (current at the air level): the fit test
    # rejects the map within a few samples of the first stance bin it contradicts
    pos, z, _, lifted, k = _lifted_gait(6)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    _, _, rel = _run(pm, pos, lifted, sigma=0.02)
    assert rel[k - 1]
    first_stance = k + int(np.argmax(z[k:] == 1))
    assert not rel[first_stance + 5]


@pytest.mark.parametrize("winsorised", [True, False])
def test_phase_map_isolated_spike_neither_alarms_nor_drags_the_template(
    winsorised: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a current sensor's glitch, 100 noise sigmas in the air, once: the map stays reliable and
    # its template moves by at most OUTLIER_SIGMAS fit deviations over the bin's visits; with
    # the winsorising turned off the same spike alarms the fit test and drags the bin
    if not winsorised:
        monkeypatch.setattr(phasemap, "OUTLIER_SIGMAS", math.inf)
    pos, z, cur = _gait(8, BINS, noise=0.02, seed=5)
    k = 6 * BINS + int(np.argmax(z[6 * BINS :] == 0))  # an air sample after six periods
    spiked = cur.copy()
    spiked[k] += 2.0
    templates = []
    for current in (cur, spiked):
        pm = PhaseMap(1, N, crossing_margin=3.0)
        _, _, rel = _run(pm, pos, current, sigma=0.02)
        templates.append(pm.mean[0])
    moved = float(np.max(np.abs(templates[1] - templates[0])))
    assert rel[k - 1]
    if winsorised:
        assert rel[k:].all()
        assert moved < 0.15
    else:
        assert not rel[k + 1]
        assert moved > 0.25


def test_phase_map_says_contact_where_its_template_predicts_the_current() -> None:
    # ours publishes contact where the state machine says air but the known template labels
    # the angle contact and predicts the current; a lifted wheel's current at the air level
    # contradicts the stance bins of its template (in the first spoke period after the lift:
    # then the bins take the air current into their variance, and ours' off-gait rule has to)
    spc = BINS
    pos, z, cur, lifted, k = _lifted_gait(7)
    edges = np.flatnonzero(np.diff(z.astype(int)) != 0) + 1
    for current, stays in ((cur, True), (lifted, False)):
        pm = PhaseMap(1, N, crossing_margin=3.0)
        says = np.zeros(pos.size, dtype=bool)
        for i in range(pos.size):
            _run_step(pm, pos, current, i, sigma=0.02)
            says[i] = pm.says_contact(0, k_sigma=3.0)
        late = np.arange(k, pos.size)
        # never in the air (but within a sample of a transition, as the map's labels)
        near = np.min(np.abs(late[:, None] - edges[None, :]), axis=1) <= 1
        assert not says[late[(z[late] == 0) & ~near]].any()
        if stays:
            assert says[late[z[late] == 1]].mean() > 0.9
        else:  # where the stance's current is far from the air level
            first = np.arange(k, k + spc)
            frac = np.mod(pos[first], PERIOD) / PERIOD
            loaded = first[(z[first] == 1) & (np.abs(1.0 - 1.6 * (frac - 0.15) / 0.5) > 0.5)]
            assert loaded.size > 10
            assert not says[loaded].any()


def test_phase_map_forget_scales_the_memory_not_the_template() -> None:
    pos, _, cur = _gait(4, BINS, noise=0.02, seed=6)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    for i in range(pos.size):
        _run_step(pm, pos, cur, i, sigma=0.02)
    weight, mean = pm.weight, pm.mean
    pm.forget(0, 0.5)
    np.testing.assert_allclose(pm.weight, 0.5 * weight)
    np.testing.assert_array_equal(pm.mean, mean)


def test_phase_map_standstill_changes_nothing() -> None:
    spc = BINS
    pos, _, cur = _gait(5, spc, noise=0.02, seed=5)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    _run(pm, pos, cur, sigma=0.02)
    before = (pm.mean.copy(), pm.weight.copy(), pm.labels.copy(), pm.reliable.copy())
    # not turning, wild currents (a jam): the template, labels and reliability are kept
    hold = np.full(50, pos[-1])
    _run(pm, hold, np.full(50, 9.0), sigma=0.02)
    np.testing.assert_array_equal(pm.mean, before[0])
    np.testing.assert_array_equal(pm.weight, before[1])
    np.testing.assert_array_equal(pm.labels, before[2])
    np.testing.assert_array_equal(pm.reliable, before[3])


def test_phase_map_keeps_a_template_per_direction() -> None:
    # forwards, then backwards over the same angles with another current: the forward template
    # is kept (only forgotten with the angle turned), and used again after the second reversal
    pos, _, cur = _gait(5, BINS, noise=0.01, seed=8)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    _run(pm, pos, cur, sigma=0.01)
    forward = pm.mean.copy()
    back = pos[-1] - (pos - pos[0])[: 2 * BINS]
    for p, c in zip(back, np.full(back.size, 5.0), strict=True):
        step = abs(p - pos[-1]) if p == back[0] else PERIOD / BINS
        _step(pm, p, step, -1.0, c)
    assert np.allclose(pm.mean, -5.0, atol=1e-9)  # backwards: its own template (x = -I)
    _step(pm, back[-1], PERIOD / BINS, 1.0, cur[0])
    changed = np.flatnonzero(~np.isclose(pm.mean[0], forward[0]))
    assert changed.size <= 2  # forwards again: the forward template, one sample learnt


def _step(pm: PhaseMap, pos: float, dphi: float, direction: float, cur: float) -> None:
    d = np.array([direction])
    one = np.ones(1)
    flag = np.ones(1, dtype=bool)
    x = np.array([direction * cur])
    pm.step(np.array([pos]), np.array([dphi]), d, x, one * 0.01, one, d * 0.2, flag, flag)


def test_ours_jam_at_standstill_is_contact() -> None:
    from rimless.detect import OursCore, StreamInput
    from rimless.params import load_params

    # learn a tripod-like gait, then stop the wheel at an air angle and drive a high current
    pos, z, cur = _gait(6, BINS, noise=0.01, seed=6)
    k_air = int(np.flatnonzero(z == 0)[-1])
    pos, cur = pos[: k_air + 1], cur[: k_air + 1]
    hold = 30
    pos_all = np.concatenate([pos, np.full(2 * hold, pos[-1])])
    cur_all = np.concatenate([cur, np.full(hold, 0.2), np.full(hold, 3.0)])
    vel = np.concatenate([np.full(pos.size, PERIOD / BINS / DT), np.zeros(2 * hold)])
    block = StreamInput(
        cur_all[:, None], pos_all[:, None], vel[:, None], np.ones((pos_all.size, 1), bool)
    )
    out = OursCore(load_params(None), ["01"], delta_s=DT).process(block).contact[:, 0]
    assert out[pos.size - 1] == 0  # in the air when it stops
    np.testing.assert_array_equal(out[pos.size : pos.size + hold], 0)  # stopped: state kept
    assert out[pos.size + hold + 3 :].all()  # jammed: contact


def test_phase_map_air_found_when_level_locked_off() -> None:
    # contact is a positive bump only (load taken over by other wheels before the foot is
    # upright) on 40 % of the period; the per-sample air level is locked at 0.5 A above the air
    # (the whole template is out of its band): the flat stretch over 60 % of the period is
    # longer than a stance's negative half can be, so the map finds the air there anyway
    spc = BINS
    rng = np.random.default_rng(3)
    k = np.arange(10 * spc)
    pos = (k + 0.5) * PERIOD / spc + 0.3
    frac = np.mod(pos, PERIOD) / PERIOD
    z = ((frac >= 0.1) & (frac < 0.5)).astype(np.uint8)
    cur = 0.2 + np.where(z == 1, np.sin(math.pi * (frac - 0.1) / 0.4), 0.0)
    cur = cur + rng.normal(0.0, 0.02, k.size)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    lab, _, _ = _run(pm, pos, cur, sigma=0.02, level=0.7)  # level locked off the air
    late = slice(6 * spc, None)
    # the air stretch is air (the bump's shallow flanks may go either way)
    air = (z[late] == 0) & (np.abs(frac[late] - 0.75) < 0.2)
    assert (lab[late][air] == 0).all()
    assert (lab[late][(z[late] == 1) & (np.abs(frac[late] - 0.3) < 0.1)] == 1).all()


def _learnt(cur_of_frac: np.ndarray, *, level: float, load_elsewhere: bool = False) -> PhaseMap:
    # one wheel, one sample per bin for ten spoke periods, noise 0.02
    spc = BINS
    rng = np.random.default_rng(4)
    k = np.arange(10 * spc)
    pos = (k + 0.5) * PERIOD / spc
    cur = np.tile(cur_of_frac, 10) + rng.normal(0.0, 0.02, k.size)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    pm.load_elsewhere[0] = load_elsewhere
    _run(pm, pos, cur, sigma=0.02, level=level)
    return pm


def test_phase_map_low_flat_level() -> None:
    frac = (np.arange(BINS) + 0.5) / BINS
    # a positive bump on 60 % of the period and the air 0.05 on the rest: the flat bottom
    bump = np.where(frac < 0.6, 0.05 + np.sin(math.pi * frac / 0.6), 0.05)
    pm = _learnt(bump, level=0.6)
    flat = pm.low_flat_level(0, min_fraction=0.25)
    assert flat is not None
    assert abs(flat - 0.05) < 0.02
    assert pm.low_flat_level(0, min_fraction=0.5) is None  # the air is shorter than that
    # the same shape below zero current: the load driving the wheel, not the air
    th = np.full(BINS, 0.1)
    assert low_flat_level(bump - 0.1, th, min_bins=0.25 * BINS) is None
    # unless a floor below it says so (the other wheels' air levels there: a sensor offset)
    low = low_flat_level(bump - 0.1, th, min_bins=0.25 * BINS, floor=-0.15)
    assert low is not None
    assert abs(low + 0.05) < 1e-9
    assert low_flat_level(bump - 0.1, th, min_bins=0.25 * BINS, floor=-0.05) is None
    # a floor above zero does not tighten the sign condition
    assert low_flat_level(bump, th, min_bins=0.25 * BINS, floor=0.2) is not None
    got = low_flat_level(bump, th, min_bins=0.25 * BINS)
    assert got is not None
    assert abs(got - 0.05) < 1e-9
    # always in contact (synchronous gait): the gravity curve falls through the air level to
    # the stance's negative end, shallow where the other wheels share the load (a band-wide
    # stretch of a third of the period), then the next spoke's touchdown; that bottom is the
    # tail of a ramp, not flat
    ramp = np.where(frac < 0.5, 1.0 - 2.0 * frac, -0.3 * (frac - 0.5) / 0.5)
    pm = _learnt(ramp, level=0.0)
    assert pm.low_flat_level(0, min_fraction=0.25) is None
    assert flat_level(pm.mean[0], np.full(BINS, 0.1), min_bins=0.25 * BINS) is not None


def test_phase_map_air_below_zero_where_the_other_wheels_carry_the_load() -> None:
    # a positive bump on 60 % of the period and the air, at -0.1 (a sensor offset larger than
    # the friction current), on the rest; the per-sample air level is locked far above it
    frac = (np.arange(BINS) + 0.5) / BINS
    bump = np.where(frac < 0.6, -0.1 + np.sin(math.pi * frac / 0.6), -0.1)
    air = np.abs(frac - 0.8) < 0.15
    top = np.abs(frac - 0.3) < 0.1
    alone = _learnt(bump, level=2.0)
    # nothing says the flat bottom below zero is not a stance's negative end: not the air
    assert not (alone.labels[0][air] == 0).all()
    # while the other wheels carry the load at this wheel's lowest (a tripod's other group,
    # ours._load_share), it is the air
    shared = _learnt(bump, level=2.0, load_elsewhere=True)
    assert (shared.labels[0][air] == 0).all()
    assert (shared.labels[0][top] == 1).all()


def test_phase_map_says_air_where_its_template_does() -> None:
    # a bump on 60 % of the period, the air on the rest: once known, the map says air at the
    # air bins (decisively: the bump would have shown there) and not at the bump's
    frac = (np.arange(BINS) + 0.5) / BINS
    bump = np.where(frac < 0.6, 0.05 + np.sin(math.pi * frac / 0.6), 0.05)
    pm = _learnt(bump, level=0.05)
    said = []
    for f in (0.8, 0.9, 0.1, 0.3):  # onwards through the air, then into the bump
        pos = np.array([(10 + f) * PERIOD])
        cur = np.interp(f, frac, bump, period=1.0)
        lab, _, _ = _run(pm, np.concatenate([pos - 0.01, pos]), np.full(2, cur), sigma=0.02)
        said.append(pm.says_air(0))
        assert said[-1] == (lab[-1] == 0)
    assert said == [True, True, False, False]
    # a map that does not know its template says nothing
    assert not PhaseMap(1, N, crossing_margin=3.0).says_air(0)


def test_phase_map_is_not_used_off_the_pace_it_was_learnt_at() -> None:
    # learnt at one bin per sample; braking to a third of that (or speeding up to three times)
    # the map is not used, at the learnt pace again it is
    pos, _, cur = _gait(6, BINS, noise=0.02, seed=12)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    _run(pm, pos, cur, sigma=0.02)
    assert pm.usable(0)
    bin_rad = PERIOD / BINS
    p = float(pos[-1])
    for factor, used in ((1.0 / 3.0, False), (3.0, False), (1.0, True), (0.75, True)):
        p += factor * bin_rad
        frac = (p % PERIOD) / PERIOD
        stance = 0.15 <= frac < 0.65
        _step(pm, p, factor * bin_rad, 1.0, 0.2 + (1.0 - 3.2 * (frac - 0.15) if stance else 0.0))
        assert pm.usable(0) == used, factor


def test_ours_standing_wheel_is_not_lifted_off_as_its_holding_current_settles() -> None:
    from rimless.detect import OursCore, StreamInput
    from rimless.params import load_params

    # a gait, stopped in the stance's negative end (the body falling forward, the current below
    # the air level); standing, the holding current settles back into the band from below: a
    # liftoff from below while turning, but a standing wheel keeps its state
    pos, z, cur = _gait(6, BINS, noise=0.01, seed=13)
    frac = np.mod(pos, PERIOD) / PERIOD
    k_stop = int(np.flatnonzero((z == 1) & (frac > 0.55))[-1])
    pos, cur = pos[: k_stop + 1], cur[: k_stop + 1]
    hold = 60
    settle = np.linspace(cur[-1], 0.2, hold)
    pos_all = np.concatenate([pos, np.full(hold, pos[-1])])
    cur_all = np.concatenate([cur, settle])
    vel = np.concatenate([np.full(pos.size, PERIOD / BINS / DT), np.zeros(hold)])
    block = StreamInput(
        cur_all[:, None], pos_all[:, None], vel[:, None], np.ones((pos_all.size, 1), bool)
    )
    out = OursCore(load_params(None), ["01"], delta_s=DT).process(block).contact[:, 0]
    assert out[pos.size - 1] == 1  # in contact when it stops
    np.testing.assert_array_equal(out[pos.size :], 1)


def test_hold_air_phase_known_answer() -> None:
    # old: air 0-29, stance 30-62, air 63-95; the new classification starts the stance at 20
    old = [0] * 30 + [1] * 33 + [0] * 33
    old_dec = [True] * 96
    new = [0] * 20 + [1] * 43 + [0] * 33
    new_dec = [False] * 96
    # in the air at bin 25: held to the old touchdown at 30, the rest is the new labels
    # (the bins behind the wheel take the new labels: it has passed them)
    lab, dec = hold_air_phase(old, old_dec, new, new_dec, at=25, step=1, max_bins=24)
    assert lab == [0] * 20 + [1] * 5 + [0] * 5 + [1] * 33 + [0] * 33
    assert dec == [False] * 25 + [True] * 5 + [False] * 66
    # at most max_bins bins
    lab, dec = hold_air_phase(old, old_dec, new, new_dec, at=22, step=1, max_bins=3)
    assert lab == [0] * 20 + [1] * 2 + [0] * 3 + [1] * 38 + [0] * 33
    # backwards rotation: the old air phase is held the other way, across the wrap
    new_back = [1] * 10 + [0] * 86
    lab, _ = hold_air_phase(old, old_dec, new_back, new_dec, at=3, step=-1, max_bins=8)
    assert lab == [0] * 4 + [1] * 6 + [0] * 86
    # a stance in progress, or no new contact at the angle: the new labels as they are
    for at, labels in ((40, [0] * 96), (10, [0] * 96), (40, new)):
        got, _ = hold_air_phase(old, old_dec, labels, new_dec, at=at, step=1, max_bins=24)
        assert got == labels


@pytest.mark.parametrize("held", [True, False])
def test_phase_map_refresh_never_starts_a_stance_mid_air(
    held: bool, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a gait whose touchdown angle drifts earlier, with noise as large against the contact
    # amplitude as at current gain 0.1: its reclassifications move the touchdown bin while the
    # wheel is in the air; the label at the wheel's angle must not go from air to contact by a
    # reclassification (only by the wheel turning into a stance)
    if not held:
        monkeypatch.setattr(
            phasemap, "hold_air_phase", lambda _o, _od, lab, dec, **_k: (list(lab), list(dec))
        )
    rng = np.random.default_rng(2)
    cycles, spc = 60, BINS
    k = np.arange(cycles * spc)
    pos = (k + 0.5) * PERIOD / spc
    frac = np.mod(pos, PERIOD) / PERIOD
    start = 0.3 - 0.15 * k / k.size  # the touchdown drifts from 30 % to 15 % of the period
    z = (frac >= start) & (frac < 0.65)
    cur = 0.2 + np.where(z, 1.0 - 1.6 * (frac - start) / (0.65 - start), 0.0)
    cur = cur + rng.normal(0.0, 0.4, k.size)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    before = pm.labels[0]
    started_mid_air = 0
    for i in range(pos.size):
        _run_step(pm, pos, cur, i, sigma=0.4)
        after = pm.labels[0]
        j = int(pm.bin_of(pos[i : i + 1])[0])
        if before[j] == 0 and after[j] == 1:
            started_mid_air += 1
        before = after
    if held:
        assert started_mid_air == 0
    else:
        assert started_mid_air > 0


def _braking_stances(depths: np.ndarray, noise: float, seed: int) -> tuple[np.ndarray, ...]:
    # one wheel, one sample per bin: in each spoke period a stance on the first 60 % that
    # brakes the wheel (its current below the air throughout), as deep as that period's entry
    # of `depths` (rough ground: the load varies from stance to stance), and the air, 0.05 A,
    # on the rest
    rng = np.random.default_rng(seed)
    frac = (np.arange(BINS) + 0.5) / BINS
    dip = np.sin(np.pi * np.minimum(frac / 0.6, 1.0))
    cur = np.concatenate([0.05 - d * dip for d in depths])
    pos = (np.arange(cur.size) + 0.5) * PERIOD / BINS
    return pos, cur + rng.normal(0.0, noise, cur.size), frac >= 0.65


def test_phase_map_finds_quiet_air_above_a_level_locked_below_it() -> None:
    # the per-sample air level is locked below the air (at -0.3 A): every bin reads contact,
    # the air is no flat bottom (the stances are below it) and spans less than FLAT_FAR_SPAN;
    # but it is far quieter over its visits than the stances, so it is the air
    depths = np.random.default_rng(3).uniform(0.5, 2.5, 12)
    pos, cur, air = _braking_stances(depths, 0.02, seed=5)
    pm = PhaseMap(1, N, crossing_margin=3.0)
    _run(pm, pos, cur, sigma=0.02, level=-0.3)
    assert (pm.labels[0][air] == 0).all()
    frac = (np.arange(BINS) + 0.5) / BINS
    assert (pm.labels[0][(frac > 0.1) & (frac < 0.5)] == 1).all()  # (its ends are in the band)
    # the same stances repeating exactly (no spread to tell): the air is not found
    pos, cur, air = _braking_stances(np.full(12, 1.5), 0.02, seed=5)
    same = PhaseMap(1, N, crossing_margin=3.0)
    _run(same, pos, cur, sigma=0.02, level=-0.3)
    assert (same.labels[0][air] == 1).all()


def _learnt_with_peers(
    cur_of_frac: np.ndarray, *, levels: list[float], load_elsewhere: bool = True
) -> PhaseMap:
    # wheels turning forwards at one sample per bin for ten spoke periods, the same current
    # shape at angles a third of the period apart, noise 0.02; wheel i's per-sample air level
    # levels[i]; whether the other wheels carry the load while wheel 0 is at its lowest
    m = len(levels)
    rng = np.random.default_rng(6)
    pm = PhaseMap(m, N, crossing_margin=3.0)
    pm.load_elsewhere[0] = load_elsewhere
    ones = np.ones(m)
    shifts = np.arange(m) * (BINS // 3)
    prev: np.ndarray | None = None
    for k in range(10 * BINS):
        pos = (k + shifts + 0.5) * PERIOD / BINS
        cur = cur_of_frac[(k + shifts) % BINS] + rng.normal(0.0, 0.02, m)
        dphi = np.zeros(m) if prev is None else np.abs(pos - prev)
        prev = pos
        pm.step(
            pos,
            dphi,
            ones,
            cur,
            np.full(m, 0.02),
            ones,
            np.asarray(levels),
            np.ones(m, dtype=bool),
            np.ones(m, dtype=bool),
        )
    return pm


def test_phase_map_takes_the_other_wheels_air_level_for_a_short_air_phase() -> None:
    # a stance bump on 85 % of the period and the air, at 0.05 A, on the rest: too short for a
    # flat bottom; wheel 0's per-sample air level is locked far above (every bin reads
    # contact), the other wheels' is the air's
    frac = (np.arange(BINS) + 0.5) / BINS
    bump = np.where(frac < 0.85, 0.05 + np.sin(math.pi * frac / 0.85), 0.05)
    air = np.abs(frac - 0.925) < 0.05
    top = np.abs(frac - 0.4) < 0.3
    pm = _learnt_with_peers(bump, levels=[2.0, 0.05, 0.05])
    assert (pm.labels[0][air] == 0).all()
    assert (pm.labels[0][top] == 1).all()
    assert abs(pm.level[0] - 0.05) < 0.02
    # with one other wheel only, nothing to take a median of: the air is not found
    alone = _learnt_with_peers(bump, levels=[2.0, 0.05])
    assert (alone.labels[0][air] == 1).all()
    # nor where the other wheels do not carry the load at wheel 0's lowest (a synchronous
    # gait: its wheels reach their stances' flat negative ends together, at that level)
    together = _learnt_with_peers(bump, levels=[2.0, 0.05, 0.05], load_elsewhere=False)
    assert (together.labels[0][air] == 1).all()
