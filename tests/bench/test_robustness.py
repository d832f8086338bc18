"""``rimless.bench.robustness``: each perturbation does what it says, and only that."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rimless.bench import quality, robustness, run_bench
from rimless.detect.synthetic import synthetic_recording
from rimless.recording import Recording


@pytest.fixture(scope="module")
def rec() -> Recording:
    return synthetic_recording(gait="tripod", duration_s=4.0, seed=3)


def _unchanged_but_current(a: Recording, b: Recording) -> None:
    assert a.motor_ids == b.motor_ids
    np.testing.assert_array_equal(a.time_s, b.time_s)
    for m in a.motor_ids:
        np.testing.assert_array_equal(a.motors[m].position_rad, b.motors[m].position_rad)
        np.testing.assert_array_equal(a.motors[m].velocity_rad_s, b.motors[m].velocity_rad_s)
        np.testing.assert_array_equal(a.ground_truth_contact[m], b.ground_truth_contact[m])


def test_quantised_current_is_on_the_grid_within_half_a_step(rec: Recording) -> None:
    before = {m: rec.motors[m].current_a.copy() for m in rec.motor_ids}
    out = robustness.quantise_current(rec, step_a=0.005)
    _unchanged_but_current(rec, out)
    for m in rec.motor_ids:
        q = out.motors[m].current_a / 0.005
        np.testing.assert_allclose(q, np.round(q), atol=1e-9)
        assert np.max(np.abs(out.motors[m].current_a - before[m])) <= 0.0025 + 1e-12
        np.testing.assert_array_equal(rec.motors[m].current_a, before[m])  # input untouched
    with pytest.raises(ValueError, match="step_a"):
        robustness.quantise_current(rec, step_a=0.0)


def test_low_pass_keeps_a_constant_and_reaches_1_minus_1_over_e_after_one_time_constant() -> None:
    base = synthetic_recording(gait="free", duration_s=1.0, seed=0)
    m0 = base.motor_ids[0]
    n = len(base)
    step = np.where(np.arange(n) >= 10, 1.0, 0.0)
    motors = dict(base.motors)
    motors[m0] = type(base.motors[m0])(
        current_a=step,
        position_rad=base.motors[m0].position_rad,
        velocity_rad_s=base.motors[m0].velocity_rad_s,
    )
    m1 = base.motor_ids[1]
    motors[m1] = type(base.motors[m1])(
        current_a=np.full(n, 0.7),
        position_rad=base.motors[m1].position_rad,
        velocity_rad_s=base.motors[m1].velocity_rad_s,
    )
    rec = Recording(
        time_s=base.time_s, sample_rate_hz=base.sample_rate_hz, motors=motors, source="step"
    )
    tau = 0.05  # 5 samples at 100 Hz
    out = robustness.low_pass_current(rec, time_constant_s=tau)
    np.testing.assert_allclose(out.motors[m1].current_a, 0.7, rtol=1e-12)  # no start transient
    y = out.motors[m0].current_a
    assert np.all(y[:10] == 0.0)
    k = round(tau * rec.sample_rate_hz)  # y[10 + j] = 1 - pole^(j + 1)
    assert y[10 + k - 1] == pytest.approx(1.0 - math.exp(-1.0), rel=1e-12)


def test_offset_and_spread_are_affine_per_wheel_and_seeded(rec: Recording) -> None:
    out = robustness.offset_current(rec, offset_a=-0.3)
    _unchanged_but_current(rec, out)
    for m in rec.motor_ids:
        np.testing.assert_allclose(out.motors[m].current_a - rec.motors[m].current_a, -0.3)
    a = robustness.spread_sensors(rec, offset_a=0.1, gain_fraction=0.2, seed=5)
    b = robustness.spread_sensors(rec, offset_a=0.1, gain_fraction=0.2, seed=5)
    c = robustness.spread_sensors(rec, offset_a=0.1, gain_fraction=0.2, seed=6)
    fits = []
    for m in rec.motor_ids:
        x, y = rec.motors[m].current_a, a.motors[m].current_a
        np.testing.assert_array_equal(y, b.motors[m].current_a)
        gain, offset = np.polyfit(x, y, 1)
        np.testing.assert_allclose(gain * x + offset, y, atol=1e-9)
        assert 0.8 <= gain <= 1.2
        assert abs(offset) <= 0.1
        fits.append((gain, offset))
    assert len(set(fits)) == len(fits)  # every wheel its own sensor
    assert not np.array_equal(
        a.motors[rec.motor_ids[0]].current_a, c.motors[rec.motor_ids[0]].current_a
    )


def test_friction_adds_its_current_in_the_direction_of_rotation(rec: Recording) -> None:
    out = robustness.add_friction(rec, friction_a=0.28)
    _unchanged_but_current(rec, out)
    for m in rec.motor_ids:
        added = out.motors[m].current_a - rec.motors[m].current_a
        speed = rec.motors[m].velocity_rad_s
        fast = np.abs(speed) > 0.1  # (tanh(w / 0.02 rad/s) is 1 to 1e-4 there)
        assert fast.any()
        np.testing.assert_allclose(added[fast], 0.28 * np.sign(speed[fast]), atol=1e-3)
        assert np.all(np.abs(added) <= 0.28 + 1e-12)


def test_red_noise_has_the_pole_as_its_lag_one_correlation() -> None:
    long = synthetic_recording(gait="free", duration_s=120.0, seed=1)
    out = robustness.add_red_noise(long, std_a=0.03, pole=0.8, seed=2)
    m = long.motor_ids[0]
    e = out.motors[m].current_a - long.motors[m].current_a
    rho = float(np.corrcoef(e[:-1], e[1:])[0, 1])
    assert rho == pytest.approx(0.8, abs=0.03)
    assert float(np.std(e)) == pytest.approx(0.03 / math.sqrt(1.0 - 0.64), rel=0.1)
    with pytest.raises(ValueError, match="pole"):
        robustness.add_red_noise(long, std_a=0.03, pole=1.0, seed=2)


def test_spikes_hit_the_given_fraction_by_exactly_the_amplitude_and_are_seeded() -> None:
    long = synthetic_recording(gait="free", duration_s=120.0, seed=1)
    out = robustness.add_spikes(long, amplitude_a=0.5, probability=0.01, seed=3)
    hits = 0
    samples = 0
    for m in long.motor_ids:
        d = out.motors[m].current_a - long.motors[m].current_a
        hit = d != 0.0
        np.testing.assert_allclose(np.abs(d[hit]), 0.5, rtol=1e-12)
        assert (d[hit] > 0).any()
        assert (d[hit] < 0).any()
        np.testing.assert_array_equal(out.motors[m].position_rad, long.motors[m].position_rad)
        hits += int(hit.sum())
        samples += d.size
    # binomial: 72 000 samples at 1 %, 720 expected, standard deviation ~27
    assert abs(hits - 0.01 * samples) < 5 * math.sqrt(0.01 * samples)
    again = robustness.add_spikes(long, amplitude_a=0.5, probability=0.01, seed=3)
    m = long.motor_ids[0]
    np.testing.assert_array_equal(again.motors[m].current_a, out.motors[m].current_a)
    none = robustness.add_spikes(long, amplitude_a=0.5, probability=0.0, seed=3)
    np.testing.assert_array_equal(none.motors[m].current_a, long.motors[m].current_a)
    with pytest.raises(ValueError, match="probability"):
        robustness.add_spikes(long, amplitude_a=0.5, probability=1.5, seed=3)


def test_decimate_keeps_every_kth_sample_with_its_truth(rec: Recording) -> None:
    out = robustness.decimate(rec, factor=2)
    assert out.sample_rate_hz == rec.sample_rate_hz / 2
    np.testing.assert_array_equal(out.time_s, rec.time_s[::2])
    for m in rec.motor_ids:
        np.testing.assert_array_equal(out.motors[m].current_a, rec.motors[m].current_a[::2])
        np.testing.assert_array_equal(out.motors[m].position_rad, rec.motors[m].position_rad[::2])
        np.testing.assert_array_equal(out.ground_truth_contact[m], rec.ground_truth_contact[m][::2])
    same = robustness.decimate(rec, factor=1)
    np.testing.assert_array_equal(same.time_s, rec.time_s)
    with pytest.raises(ValueError, match="factor"):
        robustness.decimate(rec, factor=0)


def test_wrapped_angle_is_within_one_turn_and_a_whole_number_of_turns_off(rec: Recording) -> None:
    out = robustness.wrap_angle(rec)
    for m in rec.motor_ids:
        p, q = rec.motors[m].position_rad, out.motors[m].position_rad
        assert np.all((q >= 0.0) & (q < 2.0 * math.pi))
        turns = (p - q) / (2.0 * math.pi)
        np.testing.assert_allclose(turns, np.round(turns), atol=1e-9)


def test_perturbations_have_unique_names_and_none_first(rec: Recording) -> None:
    names = [p.name for p in robustness.PERTURBATIONS]
    assert names[0] == "none"
    assert len(set(names)) == len(names)
    assert robustness.PERTURBATIONS[0].apply(rec, 1.0, 0) is rec


@pytest.mark.slow
def test_quick_robustness_section_scores_every_perturbation_at_both_gains(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(robustness, "QUICK_RUNS", 1)
    monkeypatch.setattr(quality, "QUICK_DURATION_S", 4.0)
    report = run_bench(quick=True, sections=["robustness"]).to_dict()
    section = report["robustness"]
    assert section["status"] == "measured"
    assert section["runs"] == 1
    perts = section["perturbations"]
    assert list(perts) == [p.name for p in robustness.PERTURBATIONS]
    for entry in perts.values():
        assert set(entry["by_gain"]) == {"1", "0.1"}
        for metrics in entry["by_gain"].values():
            assert 0.0 <= metrics["accuracy"] <= 1.0
    # the detector takes the encoder angle modulo a turn: wrapping it changes nothing
    assert perts["wrapped-angle"]["by_gain"] == perts["none"]["by_gain"]
    # a 50 Hz log has half the samples
    for gain in ("1", "0.1"):
        full = perts["none"]["by_gain"][gain]["n_samples"]
        assert perts["50Hz"]["by_gain"][gain]["n_samples"] == pytest.approx(full / 2, abs=6)
    assert report["targets"] == []  # reported, not a target
