"""Gravity torque at the wheel: fig. 5.1a behaviour, virtual work, ERRATA's scale check."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from rimless.model import (
    VARIANTS,
    axle_height_m,
    contact_distance_m,
    gravity_torque_nm,
    standing_spoke_deviation_rad,
)
from rimless.params import load_params

GEOMETRY = load_params().geometry
G = 9.81  # thesis sect. 3.3.2


@pytest.mark.parametrize("variant", VARIANTS)
def test_fig_5_1a_behaviour(variant: str) -> None:
    # Fig. 5.1a (thesis sect. 5.1): omega_W = 2 rad/s, n = 3. The torque starts each period of
    # 2pi/3 at its maximum, is zero with the foot upright, negative after; the period is pi s.
    omega = 2.0
    k = 3000  # samples per pi seconds
    dt = math.pi / k
    t = np.arange(0.0, 10.0, dt)
    phi = omega * t
    m_g = gravity_torque_nm(phi, GEOMETRY, wheel_load_kg=4.5758, variant=variant)
    period = 2.0 * math.pi / 3.0
    # Periodic in pi s, away from the jumps at the period boundaries.
    psi = standing_spoke_deviation_rad(phi, 3)
    smooth = np.abs(np.abs(psi[:-k]) - math.pi / 3) > 1e-2
    np.testing.assert_allclose(m_g[k:][smooth], m_g[:-k][smooth], atol=1e-6)
    assert omega * math.pi == pytest.approx(3 * period)  # three spoke periods per pi s
    for j in range(12):
        # One spoke period, a hair inside its ends (at the ends the torque jumps from its
        # minimum to its maximum, and either value is right).
        start = j * period
        local_phi = np.linspace(start + 1e-9, start + period - 1e-9, 999)
        local = gravity_torque_nm(local_phi, GEOMETRY, wheel_load_kg=4.5758, variant=variant)
        assert np.argmax(local) == 0  # largest at the start of the period
        assert np.argmin(local) == local.size - 1  # most negative at its end
        upright = start + period / 2.0  # phi = pi (mod 2pi/3): the foot stands upright
        assert float(
            gravity_torque_nm(upright, GEOMETRY, wheel_load_kg=4.5758, variant=variant)
        ) == pytest.approx(0.0, abs=1e-9)
        assert np.all(local[local_phi < upright - 1e-6] > 0)
        assert np.all(local[local_phi > upright + 1e-6] < 0)


@pytest.mark.parametrize("n", [3, 5])
def test_physical_torque_is_virtual_work_of_axle_height(n: int) -> None:
    # Quasi-static virtual work: the drive lifts m g by dh per dphi, so M_g = m g dh/dphi.
    geometry = replace(GEOMETRY, spoke_count=n)
    mass = 3.7
    phi = np.linspace(-7.0, 7.0, 1001)
    psi = standing_spoke_deviation_rad(phi, n)
    keep = np.abs(np.abs(psi) - math.pi / n) > 1e-4  # not across a touchdown kink
    h = 1e-6
    dh = (axle_height_m(phi + h, geometry) - axle_height_m(phi - h, geometry)) / (2.0 * h)
    m_g = gravity_torque_nm(phi, geometry, wheel_load_kg=mass, variant="physical")
    np.testing.assert_allclose(m_g[keep], mass * G * dh[keep], rtol=1e-6, atol=1e-7)


def test_errata_scale_check() -> None:
    # ERRATA scale check: 4.58 kg over a spoke at 60 deg needs 4.58 * 9.81 * 0.1525 *
    # sin(60 deg) = 5.9 Nm at the wheel.
    touchdown = math.pi - math.pi / 3.0  # psi = -60 deg
    m_g = float(gravity_torque_nm(touchdown, GEOMETRY, wheel_load_kg=4.58))
    assert m_g == pytest.approx(4.58 * 9.81 * 0.1525 * math.sin(math.radians(60.0)))
    assert m_g == pytest.approx(5.9, abs=0.05)


def test_thesis_torque_uses_contact_distance_as_lever() -> None:
    # Eq. 3.29 for odd n: -c(v_S) m g sin(psi), with c at v_S = pi + psi (eq. 3.27).
    phi = np.linspace(-3.0, 9.0, 241)
    psi = standing_spoke_deviation_rad(phi, 3)
    c = contact_distance_m(math.pi + psi, GEOMETRY)
    np.testing.assert_allclose(
        gravity_torque_nm(phi, GEOMETRY, wheel_load_kg=2.0, variant="thesis"),
        -c * 2.0 * G * np.sin(psi),
        atol=1e-12,
    )


@given(
    n=st.integers(min_value=2, max_value=10),
    phi=st.floats(min_value=-20.0, max_value=20.0, allow_nan=False),
    load=st.floats(min_value=0.0, max_value=50.0, allow_nan=False),
    turns=st.integers(min_value=-5, max_value=5),
    variant=st.sampled_from(VARIANTS),
)
@settings(max_examples=150, deadline=None)
def test_periodic_in_spoke_period_and_linear_in_load(
    n: int, phi: float, load: float, turns: int, variant: str
) -> None:
    geometry = replace(GEOMETRY, spoke_count=n)
    psi = float(standing_spoke_deviation_rad(phi, n))
    assume(abs(abs(psi) - math.pi / n) > 1e-6)  # not on a jump
    frac = (phi / (2.0 * math.pi / n)) % 1.0
    assume(1e-6 < frac < 1.0 - 1e-6)  # nor on one of the printed eq. 3.28 (even n)
    here = float(gravity_torque_nm(phi, geometry, wheel_load_kg=load, variant=variant))
    there = float(
        gravity_torque_nm(
            phi + turns * 2.0 * math.pi / n, geometry, wheel_load_kg=load, variant=variant
        )
    )
    assert there == pytest.approx(here, rel=1e-6, abs=1e-6)
    unit = float(gravity_torque_nm(phi, geometry, wheel_load_kg=1.0, variant=variant))
    assert here == pytest.approx(load * unit, rel=1e-12, abs=1e-12)
    if variant == "physical":
        assert here == pytest.approx(-load * G * geometry.leg_length_m * math.sin(psi), abs=1e-9)
