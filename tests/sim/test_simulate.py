"""Checks of the MuJoCo simulation against the drive-chain model and the gaits' known answers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rimless.errors import ParameterError
from rimless.model import expected_currents, standing_spoke_deviation_rad
from rimless.params import load_params
from rimless.recording import Recording
from rimless.sim import CASES, SensorModel, gait_groups, simulate

IDEAL = SensorModel.ideal()
PARAMS = load_params()


def _phi(rec: Recording, wheel_id: str) -> np.ndarray:
    ref = rec.attrs[f"ground_truth_angle_reference_rad_{wheel_id}"]
    assert isinstance(ref, float)
    return np.asarray(rec.motors[wheel_id].position_rad + ref, dtype=np.float64)


def _steady(rec: Recording, wheel_id: str, *, after_s: float) -> np.ndarray:
    """Samples with the drive on, ``after_s`` after switch-on, before switch-off."""
    en = np.asarray(rec.motors[wheel_id].enabled, dtype=bool)
    on = np.flatnonzero(en)
    mask = np.zeros(len(rec), dtype=bool)
    mask[on[0] + round(after_s * 100) : on[-1] - 5] = True
    return mask


def _touchdowns(contact: np.ndarray, time_s: np.ndarray) -> np.ndarray:
    return np.asarray(time_s[1:][np.diff(contact.astype(np.int8)) == 1], dtype=np.float64)


def test_free_spin_current_matches_model_friction() -> None:
    rec = simulate("wheel-free-spin", duration_s=3.0, speed_rad_s=2.0, seed=3, sensor=IDEAL)
    m = rec.motors["01"]
    mask = _steady(rec, "01", after_s=1.0)
    expected = expected_currents(
        PARAMS,
        angle_rad=_phi(rec, "01")[mask],
        velocity_rad_s=m.velocity_rad_s[mask],
        acceleration_rad_s2=np.zeros(int(mask.sum())),
        wheel_load_kg=0.0,
    ).free_a
    assert np.mean(m.current_a[mask]) == pytest.approx(np.mean(expected), rel=0.05)
    assert not rec.ground_truth_contact["01"].any()


def test_slow_vaulting_current_matches_model_contact_current() -> None:
    speed = 0.5
    rec = simulate("wheel-flat", duration_s=6.0, speed_rad_s=speed, seed=4, sensor=IDEAL)
    m = rec.motors["01"]
    load = rec.attrs["wheel_load_kg"]
    assert isinstance(load, float)
    phi = _phi(rec, "01")
    n = PARAMS.geometry.spoke_count
    psi = standing_spoke_deviation_rad(phi, n)
    acc = np.gradient(m.velocity_rad_s, rec.time_s)
    model = expected_currents(
        PARAMS,
        angle_rad=phi,
        velocity_rad_s=m.velocity_rad_s,
        acceleration_rad_s2=acc,
        wheel_load_kg=load,
    ).contact_a
    # away from the foot handover (an impact the quasi-static model does not describe)
    mask = _steady(rec, "01", after_s=1.0) & (np.abs(psi) < 0.75 * math.pi / n)
    assert mask.sum() > 150
    peak = float(np.max(np.abs(model[mask])))
    assert peak > 1.0  # the gravity torque dominates: a real test of the contact current
    assert np.max(np.abs(m.current_a[mask] - model[mask])) < 0.10 * peak


def test_sync_gait_on_flat_ground_keeps_contact() -> None:
    rec = simulate("rover-sync", duration_s=5.0, seed=5, sensor=IDEAL)
    for wheel_id in rec.motor_ids:
        mask = _steady(rec, wheel_id, after_s=0.5)
        assert rec.ground_truth_contact[wheel_id][mask].mean() > 0.95


def test_a_slope_costs_the_weights_power_along_it() -> None:
    # uphill at angle a the drives deliver M g sin(a) v more than on the level (v: a rimless
    # wheel advances 2 l sin(pi / n) per spoke period 2 pi / n of its angle, and its round
    # foot of radius r rolls r per radian on top); the wheels'
    # power from the current: (k_t I - tau_c) iota w (the speed stays positive), times eta_GB
    # while motoring, over it while braking (the gearbox efficiency in the direction of power
    # flow, rimless.sim.engine)
    slope = 0.2
    drive = PARAMS.drive
    power = {}
    for angle in (0.0, slope):
        rec = simulate(
            "rover-sync", duration_s=6.0, speed_rad_s=2.0, seed=3, sensor=IDEAL, slope_rad=angle
        )
        mask = _steady(rec, "01", after_s=1.5)
        current = np.array([rec.motors[w].current_a[mask] for w in rec.motor_ids])
        speed = np.array([rec.motors[w].velocity_rad_s[mask] for w in rec.motor_ids])
        assert rec.attrs["slope_rad"] == angle
        motor_torque = drive.torque_constant_nm_per_a * current - drive.coulomb_friction_nm
        motor_power = motor_torque * drive.gear_ratio * speed
        eta = drive.gearbox_efficiency
        wheel_power = np.where(motor_power > 0.0, motor_power * eta, motor_power / eta)
        power[angle] = float(wheel_power.sum(axis=0).mean())
    geo = PARAMS.geometry
    n = geo.spoke_count
    advance_m_per_rad = (
        2.0 * geo.leg_length_m * math.sin(math.pi / n) / (2.0 * math.pi / n) + geo.foot_radius_m
    )
    velocity = 2.0 * advance_m_per_rad
    expected = PARAMS.rover.total_mass_kg * PARAMS.rover.gravity_m_s2 * math.sin(slope) * velocity
    assert power[slope] - power[0.0] == pytest.approx(expected, rel=0.05)


def test_a_level_slope_is_the_default_scene() -> None:
    a = simulate("rover-tripod", duration_s=1.5, seed=4, slope_rad=0.0)
    b = simulate("rover-tripod", duration_s=1.5, seed=4)
    for w in a.motor_ids:
        np.testing.assert_array_equal(a.motors[w].current_a, b.motors[w].current_a)


def test_tripod_gait_one_touchdown_per_spoke_period_groups_alternating() -> None:
    speed = 2.0
    rec = simulate("rover-tripod", duration_s=6.0, speed_rad_s=speed, seed=6, sensor=IDEAL)
    period = 2.0 * math.pi / PARAMS.geometry.spoke_count / speed
    groups = gait_groups(PARAMS)
    assert {w for w, g in groups.items() if g == 0} == {"01", "04", "05"}
    steady = _steady(rec, "01", after_s=1.0)
    t0, t1 = rec.time_s[steady][0], rec.time_s[steady][-1]
    downs = {}
    for wheel_id in rec.motor_ids:
        td = _touchdowns(rec.ground_truth_contact[wheel_id], rec.time_s)
        downs[wheel_id] = td[(td >= t0) & (td <= t1)]
        expected = (t1 - t0) / period
        assert abs(len(downs[wheel_id]) - expected) <= 1.0, wheel_id
        assert np.all(np.diff(downs[wheel_id]) > 0.7 * period), wheel_id
    for t in downs["01"]:
        same = np.min(np.abs(downs["04"] - t))
        other = np.min(np.abs(downs["02"] - t))
        assert same < 0.2 * period
        assert 0.3 * period < other < 0.7 * period


@pytest.mark.parametrize(("case", "wheel_id"), [("wheel-crevice", "01"), ("rover-bench", "06")])
def test_blocked_wheel_stalls_at_current_limit_and_trips(case: str, wheel_id: str) -> None:
    rec = simulate(case, duration_s=3.0, seed=7, sensor=IDEAL)
    m = rec.motors[wheel_id]
    assert np.max(m.current_a) > 0.9 * PARAMS.drive.current_limit_a
    assert rec.attrs[f"tripped_{wheel_id}"] is True
    trip = rec.attrs[f"trip_time_s_{wheel_id}"]
    assert isinstance(trip, float)
    after = rec.time_s > trip + 0.02
    assert m.enabled is not None
    assert not np.any(m.enabled[after])
    assert np.all(m.current_a[after] == 0.0)
    if case == "rover-bench":
        assert rec.attrs["tripped_02"] is False  # the free wheels keep spinning


def test_contact_happens_with_the_foot_down() -> None:
    rec = simulate("wheel-fixed-height", duration_s=4.0, seed=8, sensor=IDEAL)
    contact = rec.ground_truth_contact["01"].astype(bool)
    assert 0.05 < contact.mean() < 0.6
    psi = standing_spoke_deviation_rad(_phi(rec, "01"), PARAMS.geometry.spoke_count)
    assert np.max(np.abs(psi[contact])) < 0.5 * math.pi / PARAMS.geometry.spoke_count


def test_deterministic_for_a_seed() -> None:
    a = simulate("rover-rough", duration_s=2.0, seed=11)
    b = simulate("rover-rough", duration_s=2.0, seed=11)
    c = simulate("rover-rough", duration_s=2.0, seed=12)
    np.testing.assert_array_equal(a.time_s, b.time_s)
    for w in a.motor_ids:
        np.testing.assert_array_equal(a.motors[w].current_a, b.motors[w].current_a)
        np.testing.assert_array_equal(a.motors[w].position_rad, b.motors[w].position_rad)
        np.testing.assert_array_equal(a.ground_truth_contact[w], b.ground_truth_contact[w])
    assert dict(a.attrs) == dict(b.attrs)
    assert not np.array_equal(
        a.motors["01"].current_a[: len(c)], c.motors["01"].current_a[: len(a)]
    )


def test_recording_layout_and_standby() -> None:
    rec = simulate("rover-tripod", duration_s=3.0, seed=2, current_gain=0.1)
    assert rec.motor_ids == ("01", "02", "03", "04", "05", "06")
    assert rec.sample_rate_hz == 100.0
    assert set(rec.ground_truth_contact) == set(rec.motor_ids)
    assert rec.attrs["case"] == "rover-tripod"
    assert rec.attrs["gait"] == "tripod"
    for w in rec.motor_ids:
        m = rec.motors[w]
        assert m.enabled is not None
        assert m.velocity_command_rad_s is not None
        assert m.position_rad[0] == 0.0  # the encoder counts from power-up
        standby = ~m.enabled
        assert standby[:10].all()
        assert standby[-10:].all()
        first_on = int(np.flatnonzero(m.enabled)[0])
        last_on = int(np.flatnonzero(m.enabled)[-1])
        quiet = np.r_[m.current_a[:first_on], m.current_a[last_on + 4 :]]  # release spike aside
        assert np.max(np.abs(quiet)) < 0.05
    assert np.all(np.diff(rec.time_s) > 0)


def test_five_spokes_and_rough_terrain() -> None:
    import dataclasses

    params = dataclasses.replace(
        PARAMS, geometry=dataclasses.replace(PARAMS.geometry, spoke_count=5)
    )
    rec = simulate("rover-tripod", duration_s=3.0, seed=1, params=params, terrain="rough")
    assert rec.attrs["spoke_count"] == 5
    assert rec.attrs["terrain"] == "rough:1"
    assert all(rec.ground_truth_contact[w].any() for w in rec.motor_ids)


def _commands(rec: Recording, wheel_id: str) -> np.ndarray:
    # the commanded velocity while the drive is enabled, rad/s
    trace = rec.motors[wheel_id]
    assert trace.velocity_command_rad_s is not None
    return np.asarray(trace.velocity_command_rad_s[trace.enabled], dtype=np.float64)


def test_an_operator_drives_any_case_with_stops_reversals_and_speed_changes() -> None:
    """``commands="operator"``: the random commands of ``rover-rough`` (Protocol A case 5) for any
    case, e.g. the lifted rover of case 1 driven from a gamepad; each case's own default is kept
    (and recorded in the ``commands`` attr)."""
    rec = simulate("rover-lifted", commands="operator", duration_s=30.0, seed=3, sensor=IDEAL)
    assert rec.attrs["commands"] == "operator"
    cmd = _commands(rec, "01")
    assert (cmd < 0.0).any()
    assert (cmd > 0.0).any()
    assert (cmd == 0.0).any()
    assert len(np.unique(cmd)) >= 4
    assert not any(rec.ground_truth_contact[w].any() for w in rec.motor_ids)  # in the air
    wheel = simulate("wheel-free-spin", commands="operator", duration_s=20.0, seed=1)
    assert len(np.unique(_commands(wheel, "01"))) >= 3
    assert simulate("rover-lifted", duration_s=1.0).attrs["commands"] == "constant"
    assert simulate("rover-rough", duration_s=1.0).attrs["commands"] == "operator"
    steady = simulate("rover-rough", commands="constant", duration_s=2.0, speed_rad_s=1.5)
    held = _commands(steady, "01")
    assert held.max() == pytest.approx(1.5)  # (ramped up, then held)
    assert held.min() >= 0.0


def test_bad_arguments_name_the_key() -> None:
    with pytest.raises(ParameterError, match="case"):
        simulate("rover-flying")
    with pytest.raises(ParameterError, match="gait"):
        simulate("rover-sync", gait="tripod")
    with pytest.raises(ParameterError, match="terrain"):
        simulate("wheel-flat", terrain="bumpy")
    with pytest.raises(ParameterError, match="current_gain"):
        simulate("wheel-flat", current_gain=0.0)
    with pytest.raises(ParameterError, match="commands"):
        simulate("rover-lifted", commands="gamepad")
    for slope in (0.6, float("nan")):
        with pytest.raises(ParameterError, match="slope_rad"):
            simulate("rover-sync", slope_rad=slope)
    assert len(CASES) == 10
