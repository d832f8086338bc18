"""Expected currents: both variants against hand-evaluated equations and energy balances."""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rimless.errors import ParameterError
from rimless.model import (
    DEFAULT_PHI_MIN_RAD,
    VARIANTS,
    expected_currents,
    gravity_torque_nm,
    inertia_at_motor_kg_m2,
    inertia_at_wheel_kg_m2,
    wheel_inertia,
)
from rimless.params import Params, load_params

PARAMS = load_params()
D = PARAMS.drive
IOTA = 66.0  # thesis sect. 3.2.1
ETA = 0.72  # thesis sect. 3.2.1
K_T = 0.0603  # maxon RE 40 148867 datasheet (ERRATA 7)
J_R = 1.37e-5 + 1.5e-6  # rotor + gearbox, maxon datasheets (ERRATA 4)
J_W = wheel_inertia(PARAMS.geometry, PARAMS.masses).wheel_inertia_kg_m2
TOUCHDOWN = math.pi - math.pi / 3.0  # n = 3, psi = -60 deg
NO_FRICTION: dict[str, Any] = {"coulomb_friction_nm": 0.0, "viscous_friction_nm_s_per_rad": 0.0}


def _no_rotor(params: Params) -> Params:
    # The smallest rotor the parameter types allow: isolates the gearbox.
    return replace(
        params, drive=replace(params.drive, motor_inertia_kg_m2=1e-30, gearbox_inertia_kg_m2=0.0)
    )


def test_parameters_are_the_datasheet_values() -> None:
    assert (D.gear_ratio, D.gearbox_efficiency, D.torque_constant_nm_per_a) == (IOTA, ETA, K_T)
    assert D.motor_inertia_kg_m2 + D.gearbox_inertia_kg_m2 == pytest.approx(J_R)


def test_inertia_seen_at_wheel_and_motor() -> None:
    # ERRATA 5: J_W + iota^2 (J_GB + J_M) at the wheel, J_W / iota^2 + J_GB + J_M at the motor.
    assert inertia_at_wheel_kg_m2(PARAMS) == pytest.approx(J_W + IOTA**2 * J_R)
    assert inertia_at_motor_kg_m2(PARAMS) == pytest.approx(J_W / IOTA**2 + J_R)
    # Eq. 3.16 as printed: J_tot = iota (J_W / iota + J_GB + J_M), with the thesis's J_W.
    j_w_thesis = wheel_inertia(PARAMS.geometry, PARAMS.masses, variant="thesis")
    assert j_w_thesis.wheel_inertia_kg_m2 == pytest.approx(2.7911e-3, rel=1e-3)
    j_tot = IOTA * (j_w_thesis.wheel_inertia_kg_m2 / IOTA + J_R)
    assert inertia_at_wheel_kg_m2(PARAMS, variant="thesis") == pytest.approx(j_tot)


def test_errata_scale_check_current() -> None:
    # ERRATA: 4.58 kg over a spoke at 60 deg: 5.9 Nm at the wheel, about 2 A of winding current
    # through 66:1 at 72 %.
    cur = expected_currents(
        PARAMS, angle_rad=TOUCHDOWN, velocity_rad_s=2.0, acceleration_rad_s2=0.0, wheel_load_kg=4.58
    )
    m_g = 4.58 * 9.81 * 0.1525 * math.sin(math.radians(60.0))
    assert float(cur.gravity_torque_nm) == pytest.approx(m_g)
    extra = float(cur.contact_a - cur.free_a)
    assert extra == pytest.approx(m_g / (IOTA * ETA * K_T), rel=1e-9)
    assert extra == pytest.approx(2.0, abs=0.1)


def test_free_wheel_at_constant_speed_draws_the_no_load_current() -> None:
    # The datasheet's no-load current is what the model's Coulomb friction k_t I_0 costs.
    cur = expected_currents(
        PARAMS, angle_rad=1.0, velocity_rad_s=2.0, acceleration_rad_s2=0.0, wheel_load_kg=4.0
    )
    assert float(cur.free_a) == pytest.approx(D.no_load_current_a, rel=1e-9)
    back = expected_currents(
        PARAMS, angle_rad=1.0, velocity_rad_s=-2.0, acceleration_rad_s2=0.0, wheel_load_kg=4.0
    )
    assert float(back.free_a) == pytest.approx(-D.no_load_current_a, rel=1e-9)


def test_friction_overrides() -> None:
    kw: dict[str, Any] = {"angle_rad": 1.0, "velocity_rad_s": 2.0, "acceleration_rad_s2": 0.0}
    base = expected_currents(PARAMS, wheel_load_kg=4.0, **kw)
    fitted = expected_currents(
        PARAMS,
        wheel_load_kg=4.0,
        coulomb_friction_nm=0.01,
        viscous_friction_nm_s_per_rad=1e-4,
        **kw,
    )
    assert float(fitted.free_a) == pytest.approx((0.01 + 1e-4 * IOTA * 2.0) / K_T)
    assert float(fitted.contact_a - fitted.free_a) == pytest.approx(
        float(base.contact_a - base.free_a)
    )
    thesis = expected_currents(PARAMS, wheel_load_kg=4.0, variant="thesis", **kw)
    thesis_fitted = expected_currents(
        PARAMS, wheel_load_kg=4.0, variant="thesis", coulomb_friction_nm=1.0, **kw
    )
    assert float(thesis.free_a) == float(thesis_fitted.free_a)  # physical only


def test_acceleration_motoring_and_braking() -> None:
    kw: dict[str, Any] = {"angle_rad": 1.0, "wheel_load_kg": 0.0, **NO_FRICTION}
    accel = expected_currents(PARAMS, velocity_rad_s=2.0, acceleration_rad_s2=5.0, **kw)
    # Rotor inertia on the motor side, wheel inertia through the gearbox (motoring: / eta).
    assert float(accel.free_motor_torque_nm) == pytest.approx(
        J_W * 5.0 / (IOTA * ETA) + J_R * IOTA * 5.0
    )
    brake = expected_currents(PARAMS, velocity_rad_s=2.0, acceleration_rad_s2=-5.0, **kw)
    # Braking the wheel: it drives the gearbox backwards (* eta).
    assert float(brake.free_motor_torque_nm) == pytest.approx(
        -J_W * 5.0 * ETA / IOTA - J_R * IOTA * 5.0
    )
    assert float(accel.free_a) == pytest.approx(float(accel.free_motor_torque_nm) / K_T)


@pytest.mark.parametrize("direction", [1.0, -1.0])
def test_efficiency_in_the_direction_of_power_flow(direction: float) -> None:
    # Gravity only (no acceleration, no friction): power at the gearbox's two shafts.
    omega = 2.0 * direction
    lifting = TOUCHDOWN + 0.2 if direction > 0 else TOUCHDOWN + 1.8  # M_g omega > 0
    falling = TOUCHDOWN + 1.8 if direction > 0 else TOUCHDOWN + 0.2  # M_g omega < 0
    for phi, motoring in ((lifting, True), (falling, False)):
        cur = expected_currents(
            PARAMS,
            angle_rad=phi,
            velocity_rad_s=omega,
            acceleration_rad_s2=0.0,
            wheel_load_kg=4.58,
            **NO_FRICTION,
        )
        p_wheel = float(cur.gravity_torque_nm) * omega  # power the wheel takes from the gearbox
        p_motor = float(cur.contact_motor_torque_nm) * IOTA * omega  # power the motor gives it
        assert (p_wheel > 0) == motoring
        if motoring:
            assert p_motor * ETA == pytest.approx(p_wheel)  # the motor pays the loss
        else:
            assert p_motor == pytest.approx(ETA * p_wheel)  # the wheel pays it
        assert p_motor - p_wheel >= 0  # either way the gearbox dissipates


@given(
    phi=st.floats(min_value=-10.0, max_value=10.0),
    omega=st.floats(min_value=-5.0, max_value=5.0),
    alpha=st.floats(min_value=-50.0, max_value=50.0),
    load=st.floats(min_value=0.0, max_value=10.0),
)
@settings(max_examples=150, deadline=None)
def test_drive_chain_never_creates_energy(
    phi: float, omega: float, alpha: float, load: float
) -> None:
    # Power into the motor shaft >= rate of change of kinetic energy + power into gravity, at
    # every speed, including the smoothed region around omega = 0.
    cur = expected_currents(
        _no_rotor(PARAMS),
        angle_rad=phi,
        velocity_rad_s=omega,
        acceleration_rad_s2=alpha,
        wheel_load_kg=load,
    )
    p_motor = float(cur.contact_motor_torque_nm) * IOTA * omega
    p_useful = (J_W * alpha + float(cur.gravity_torque_nm)) * omega
    assert p_motor - p_useful >= -1e-12 * (1.0 + abs(p_useful))


def test_smooth_through_zero_speed() -> None:
    omega = np.linspace(-0.1, 0.1, 2001)
    cur = expected_currents(
        PARAMS,
        angle_rad=TOUCHDOWN + 0.3,
        velocity_rad_s=omega,
        acceleration_rad_s2=0.0,
        wheel_load_kg=4.58,
    )
    for current in (cur.free_a, cur.contact_a):
        assert np.all(np.isfinite(current))
        steps = np.abs(np.diff(current))
        assert steps.max() < 0.01  # no jump at omega = 0 (a sign() would jump by 2 I_0)
    assert float(cur.free_a[1000]) == pytest.approx(0.0, abs=1e-12)  # zero at standstill


def _thesis_by_hand(phi: float, omega: float, alpha: float, load: float) -> tuple[float, float]:
    # Eq. 3.16, 3.17, 3.21, 3.29-3.31 as printed, evaluated in plain floats.
    j_w = wheel_inertia(PARAMS.geometry, PARAMS.masses, variant="thesis").wheel_inertia_kg_m2
    j_tot = IOTA * (j_w / IOTA + D.gearbox_inertia_kg_m2 + D.motor_inertia_kg_m2)
    m_f = j_tot * IOTA * (alpha + (1.0 - ETA) / 2.0 * omega**2 / phi)
    v = 2.0 * math.pi / 3.0
    v_s = math.pi - v / 2.0 + math.fmod(phi, v) % v
    ell, r = 0.1525, 0.0305
    a, b = -ell * math.sin(v_s), ell * math.cos(v_s) - r
    m_g = math.hypot(a, b) * load * 9.81 * math.sin(math.atan2(b + r, a) - math.pi / 2.0)
    scale = IOTA * omega / (0.92 * 48.0)  # eta_M, V_B: thesis sect. 3.2.1, 3.2.3
    return m_f * scale, (m_f + m_g) * scale


@pytest.mark.parametrize(
    ("phi", "omega", "alpha", "load"),
    [(0.5, 2.0, 0.0, 4.5758), (3.7, 2.0, 1.0, 2.7522), (12.0, -1.5, -3.0, 2.6719), (-2.0, 1, 2, 1)],
)
def test_thesis_variant_as_printed(phi: float, omega: float, alpha: float, load: float) -> None:
    cur = expected_currents(
        PARAMS,
        angle_rad=phi,
        velocity_rad_s=omega,
        acceleration_rad_s2=alpha,
        wheel_load_kg=load,
        variant="thesis",
    )
    free, contact = _thesis_by_hand(phi, omega, alpha, load)
    assert float(cur.free_a) == pytest.approx(free, rel=1e-9)
    assert float(cur.contact_a) == pytest.approx(contact, rel=1e-9)
    assert cur.variant == "thesis"


def test_thesis_friction_singularity_is_guarded() -> None:
    kw: dict[str, Any] = {"velocity_rad_s": 2.0, "acceleration_rad_s2": 0.0, "wheel_load_kg": 4.0}
    at_zero = expected_currents(PARAMS, angle_rad=0.0, variant="thesis", **kw)
    at_min = expected_currents(PARAMS, angle_rad=DEFAULT_PHI_MIN_RAD, variant="thesis", **kw)
    assert np.isfinite(float(at_zero.free_a))
    assert float(at_zero.free_a) == pytest.approx(float(at_min.free_a))
    below = expected_currents(PARAMS, angle_rad=-DEFAULT_PHI_MIN_RAD / 2, variant="thesis", **kw)
    assert float(below.free_a) == pytest.approx(-float(at_min.free_a))  # the sign of phi
    wider = expected_currents(PARAMS, angle_rad=0.0, variant="thesis", phi_min_rad=0.5, **kw)
    at_half = expected_currents(PARAMS, angle_rad=0.5, variant="thesis", **kw)
    assert float(wider.free_a) == pytest.approx(float(at_half.free_a))
    with pytest.raises(ParameterError, match="phi_min_rad"):
        expected_currents(PARAMS, angle_rad=0.0, variant="thesis", phi_min_rad=0.0, **kw)


arrays = st.lists(
    st.tuples(
        st.floats(-10.0, 10.0), st.floats(-4.0, 4.0), st.floats(-30.0, 30.0), st.floats(0.0, 8.0)
    ),
    min_size=1,
    max_size=20,
)


@given(rows=arrays, variant=st.sampled_from(VARIANTS))
@settings(max_examples=60, deadline=None)
def test_vectorised_equals_scalar(
    rows: list[tuple[float, float, float, float]], variant: str
) -> None:
    phi, omega, alpha, load = (np.array(col) for col in zip(*rows, strict=True))
    whole = expected_currents(
        PARAMS,
        angle_rad=phi,
        velocity_rad_s=omega,
        acceleration_rad_s2=alpha,
        wheel_load_kg=load,
        variant=variant,
    )
    assert whole.free_a.shape == phi.shape
    for i, (p, w, a, m) in enumerate(rows):
        one = expected_currents(
            PARAMS,
            angle_rad=p,
            velocity_rad_s=w,
            acceleration_rad_s2=a,
            wheel_load_kg=m,
            variant=variant,
        )
        for name in (
            "free_a",
            "contact_a",
            "gravity_torque_nm",
            "free_motor_torque_nm",
            "contact_motor_torque_nm",
        ):
            assert float(getattr(whole, name)[i]) == float(getattr(one, name))


def test_broadcasting_and_bad_inputs() -> None:
    phi = np.linspace(0.0, 6.0, 7)
    cur = expected_currents(
        PARAMS, angle_rad=phi, velocity_rad_s=2.0, acceleration_rad_s2=0.0, wheel_load_kg=4.0
    )
    assert cur.contact_a.shape == (7,)
    assert cur.contact_a.dtype == np.float64
    np.testing.assert_allclose(
        cur.gravity_torque_nm, gravity_torque_nm(phi, PARAMS.geometry, wheel_load_kg=4.0)
    )
    with pytest.raises(ParameterError, match="different shapes"):
        expected_currents(
            PARAMS,
            angle_rad=phi,
            velocity_rad_s=np.ones(3),
            acceleration_rad_s2=0.0,
            wheel_load_kg=4.0,
        )
    with pytest.raises(ParameterError, match="wheel_load_kg"):
        expected_currents(
            PARAMS, angle_rad=phi, velocity_rad_s=2.0, acceleration_rad_s2=0.0, wheel_load_kg=-1.0
        )
    with pytest.raises(ParameterError, match="variant"):
        expected_currents(
            PARAMS,
            angle_rad=0.0,
            velocity_rad_s=2.0,
            acceleration_rad_s2=0.0,
            wheel_load_kg=1.0,
            variant="dymola",
        )
    with pytest.raises(ParameterError, match="velocity_scale_rad_s"):
        expected_currents(
            PARAMS,
            angle_rad=0.0,
            velocity_rad_s=2.0,
            acceleration_rad_s2=0.0,
            wheel_load_kg=1.0,
            velocity_scale_rad_s=0.0,
        )


def _physical_as_first_written(
    phi: np.ndarray, w: np.ndarray, a: np.ndarray, m: np.ndarray, tau_c: float, visc: float
) -> tuple[np.ndarray, np.ndarray]:
    """The physical variant as first written (one exp per gearbox pass, no in-place steps)."""
    iota, eta = D.gear_ratio, D.gearbox_efficiency
    j_w = wheel_inertia(PARAMS.geometry, PARAMS.masses).wheel_inertia_kg_m2
    m_b = np.broadcast_to(m, phi.shape)
    m_g = gravity_torque_nm(phi, PARAMS.geometry, wheel_load_kg=m_b)
    s = np.tanh(w / 0.02)

    def through(t: np.ndarray) -> np.ndarray:
        return np.asarray(t * np.exp(-(np.sign(t) * s) * np.log(eta)) / iota)

    side = (D.gearbox_inertia_kg_m2 + D.motor_inertia_kg_m2) * iota * a + tau_c * s
    side = side + visc * iota * w
    k_t = D.torque_constant_nm_per_a
    return (through(j_w * a) + side) / k_t, (through(j_w * a + m_g) + side) / k_t


@pytest.mark.parametrize("friction", [(0.0, 0.0), (0.01, 2e-5)])
def test_physical_currents_bit_identical_to_the_plain_formula(
    friction: tuple[float, float],
) -> None:
    rng = np.random.default_rng(7)
    phi = rng.uniform(-20.0, 20.0, (400, 3))
    w = rng.normal(0.0, 1.0, (400, 3)) * rng.choice([1e-4, 1.0], (400, 3))
    a = rng.normal(0.0, 5.0, (400, 3))
    a[:5] = 0.0
    m = np.array([0.0, 3.0, 7.5])
    ec = expected_currents(
        PARAMS,
        angle_rad=phi,
        velocity_rad_s=w,
        acceleration_rad_s2=a,
        wheel_load_kg=m,
        coulomb_friction_nm=friction[0],
        viscous_friction_nm_s_per_rad=friction[1],
    )
    free, contact = _physical_as_first_written(phi, w, a, m, *friction)
    np.testing.assert_array_equal(ec.free_a, free)
    np.testing.assert_array_equal(ec.contact_a, contact)
    one = expected_currents(
        PARAMS, angle_rad=1.0, velocity_rad_s=-0.5, acceleration_rad_s2=2.0, wheel_load_kg=3.0
    )
    assert np.shape(one.free_a) == ()
    assert np.isfinite(one.contact_a)
