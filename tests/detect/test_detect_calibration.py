"""Calibration: friction terms only where the recordings can identify them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rimless.detect import calibrate, load_calibration, save_calibration
from rimless.detect.modelterms import model_terms
from rimless.detect.synthetic import synthetic_recording
from rimless.errors import RimlessError
from rimless.params import load_params
from rimless.recording import MotorTrace, Recording

PARAMS = load_params(None)


def _free_wheel(velocity_rad_s: np.ndarray, *, seed: int = 0) -> Recording:
    """One wheel in the air at current gain 1: current = offset + Coulomb sgn(w) + viscous w +
    the model's inertia current + noise, A."""
    rng = np.random.default_rng(seed)
    dt = 0.01
    t = np.arange(velocity_rad_s.size, dtype=np.float64) * dt
    pos = np.cumsum(velocity_rad_s) * dt
    inertia, _ = model_terms(
        PARAMS,
        "01",
        angle_rad=pos,
        velocity_rad_s=velocity_rad_s,
        acceleration_rad_s2=np.gradient(velocity_rad_s, dt),
        variant="physical",
    )
    cur = (
        -0.05
        + 0.2 * np.sign(velocity_rad_s)
        + 0.03 * velocity_rad_s
        + inertia
        + rng.normal(0.0, 0.02, t.size)
    )
    trace = MotorTrace(cur, pos, velocity_rad_s, np.ones(t.size, dtype=bool))
    return Recording(time_s=t, sample_rate_hz=100.0, motors={"01": trace}, source="free.h5")


def test_one_direction_at_one_speed_fits_no_friction_and_a_sane_offset() -> None:
    # 2 rad/s one way with 1 % of speed noise: the speed column is nearly the offset's, and an
    # unrestricted fit trades them without bound (2.7e5 A on the benchmark suite's wheel-flat)
    w = 2.0 * (1.0 + 0.01 * np.random.default_rng(1).standard_normal(3000))
    cal = calibrate([_free_wheel(w)], params=PARAMS).calibration.wheels["01"]
    assert not cal.coulomb_identified
    assert not cal.viscous_identified
    assert cal.coulomb_friction_nm == 0.0
    assert cal.viscous_friction_nm_s_per_rad == 0.0
    # the offset holds the free current at that speed: -0.05 + 0.2 + 0.06
    assert cal.offset_a == pytest.approx(0.21, abs=0.01)


def test_both_directions_and_a_spread_of_speeds_fit_both_frictions() -> None:
    t = np.arange(6000) * 0.01
    w = 3.0 * np.sin(2.0 * math.pi * t / 20.0)
    cal = calibrate([_free_wheel(w, seed=2)], params=PARAMS).calibration.wheels["01"]
    assert cal.coulomb_identified
    assert cal.viscous_identified
    k_t = PARAMS.drive.torque_constant_nm_per_a
    iota = PARAMS.drive.gear_ratio
    assert cal.offset_a == pytest.approx(-0.05, abs=0.02)
    assert cal.gain * cal.coulomb_friction_nm / k_t == pytest.approx(0.2, abs=0.02)
    assert cal.gain * cal.viscous_friction_nm_s_per_rad * iota / k_t == pytest.approx(
        0.03, abs=0.01
    )


def test_identified_flags_round_trip_and_are_checked(tmp_path: Path) -> None:
    w = np.full(2000, 1.5)
    cal = calibrate([_free_wheel(w, seed=3)], params=PARAMS).calibration
    path = tmp_path / "cal.toml"
    save_calibration(path, cal, force=False)
    back = load_calibration(path).wheels["01"]
    assert not back.coulomb_identified
    assert not back.viscous_identified
    assert "coulomb_identified = false" in path.read_text("utf-8")
    bad = tmp_path / "bad.toml"
    bad.write_text("[wheels.01]\ngain = 1.0\nviscous_identified = 1\n")
    with pytest.raises(RimlessError, match=r"bad.toml: wheels.01.viscous_identified"):
        load_calibration(bad)


def test_summary_marks_what_was_not_identified() -> None:
    w = np.full(2000, -1.5)
    res = calibrate([_free_wheel(w, seed=4)], params=PARAMS)
    row = res.summary_lines()[1].split()
    assert row[0] == "01"
    assert row[3] == "-"
    assert row[4] == "-"


@pytest.mark.parametrize("gain", [0.1, 1.0])
def test_a_lifted_rover_is_not_calibrated_from_noise_taken_as_contact(gain: float) -> None:
    # wheels in the air: the alternation used to label ~40 % of the samples contact and take the
    # gravity coefficient, 1-3 % of the true gain, as the gain
    rec = synthetic_recording(gait="free", duration_s=8.0, seed=1, gain=gain, noise_fraction=0.05)
    cal = calibrate([rec], params=PARAMS).calibration
    for w in cal.wheels.values():
        assert w.contact_fraction == 0.0
        if w.gain_identified:  # from the inertia current
            assert 0.3 * gain < w.gain < 3.5 * gain
        else:
            assert w.gain == 1.0
    assert any(not w.gain_identified for w in cal.wheels.values())
    assert any(w.gain_identified for w in cal.wheels.values())
    lines = calibrate([rec], params=PARAMS).summary_lines()
    assert any(line.split()[1] == "-" for line in lines[1:])


def test_gain_identified_round_trips(tmp_path: Path) -> None:
    rec = synthetic_recording(gait="free", duration_s=8.0, seed=1, gain=0.1, noise_fraction=0.05)
    cal = calibrate([rec], params=PARAMS).calibration
    path = tmp_path / "cal.toml"
    save_calibration(path, cal, force=False)
    back = load_calibration(path)
    for mid, w in cal.wheels.items():
        assert back.wheels[mid].gain_identified == w.gain_identified


def test_a_wheel_that_never_turns_has_nothing_identified() -> None:
    cal = calibrate([_free_wheel(np.zeros(500))], params=PARAMS).calibration.wheels["01"]
    assert cal.n_samples == 0
    assert not cal.gain_identified
    assert not cal.coulomb_identified
    assert not cal.viscous_identified


@pytest.mark.parametrize("gain", [1.0, 0.1])
def test_a_tripod_gaits_offset_is_fitted_from_its_air(gain: float) -> None:
    # MuJoCo: fitted with the gravity term, the offset took up whatever mean the model's
    # static-load gravity term misses in motion (0.24-1.1 A per unit gain on this run); from
    # the samples our detector decided are air it is the offset and the friction current
    # (0.069 A at SCOUT's friction), whatever the current's scale
    from rimless.sim import simulate

    rec = simulate("rover-tripod", duration_s=8.0, seed=1, current_gain=gain)
    cal = calibrate([rec], params=PARAMS).calibration
    errors = [
        abs(w.offset_a - float(rec.attrs[f"ground_truth_current_offset_a_{mid}"]))
        / float(rec.attrs[f"ground_truth_current_gain_{mid}"])
        for mid, w in cal.wheels.items()
    ]
    assert len(errors) == 6
    assert float(np.median(errors)) < 0.2
    assert max(errors) < 0.35


def test_the_two_stage_fit_recovers_offset_friction_and_gain_exactly() -> None:
    # a known answer: the current is the design's linear model, the inertia and gravity terms
    # at one gain, the gravity term only where the wheel is in contact
    from rimless.detect.calibration import _final_fit

    rng = np.random.default_rng(3)
    n = 600
    w = rng.uniform(-3.0, 3.0, n)
    contact = rng.random(n) < 0.6
    X = np.column_stack(
        [
            np.ones(n),
            np.sign(w),
            w,
            rng.normal(0.0, 1.0, n),
            np.where(contact, rng.normal(0.0, 2.0, n), 0.0),
        ]
    )
    truth = np.array([-0.05, 0.2, 0.03, 0.7, 0.7])
    y = X @ truth
    beta, resid, used, coulomb, viscous = _final_fit(y, X, two_stage=True)
    np.testing.assert_allclose(beta, truth, atol=1e-9)
    assert coulomb
    assert viscous
    assert float(np.abs(resid).max()) < 1e-9
    assert used is X
