"""Standing spoke, contact vector and axle height on flat ground (thesis eq. 3.24-3.28)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rimless.errors import ParameterError
from rimless.model import (
    axle_height_m,
    contact_distance_m,
    contact_vector_m,
    standing_spoke_angle_rad,
    standing_spoke_deviation_rad,
)
from rimless.params import load_params

GEOMETRY = load_params().geometry
L = 0.1525  # thesis sect. 3.3.1: l = 27.5 mm + 125 mm
R = 0.0305  # thesis table 3.1: h_F, the foot radius

angles = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)
spoke_counts = st.integers(min_value=2, max_value=12)


@given(phi=angles, n=spoke_counts)
@settings(max_examples=100, deadline=None)
def test_psi_lies_in_the_half_open_period(phi: float, n: int) -> None:
    psi = float(standing_spoke_deviation_rad(phi, n))
    assert -math.pi / n <= psi < math.pi / n
    # psi is the spoke (phi + k 2pi/n) closest to the downward vertical (pi).
    k = (psi - (phi - math.pi)) / (2.0 * math.pi / n)
    assert k == pytest.approx(round(k), abs=1e-6)


def test_psi_landmarks() -> None:
    for n in (2, 3, 4, 5, 6):
        # Standing on the reference foot (phi = pi): upright.
        assert float(standing_spoke_deviation_rad(math.pi, n)) == pytest.approx(0.0, abs=1e-12)
        # Half a spoke period earlier: the touchdown, psi = -pi/n.
        touchdown = math.pi - math.pi / n
        assert float(standing_spoke_deviation_rad(touchdown, n)) == pytest.approx(-math.pi / n)
    # n = 3 at phi = 0 (reference foot up): the two others at +-60 deg, a touchdown.
    assert float(standing_spoke_deviation_rad(0.0, 3)) == pytest.approx(-math.pi / 3)
    # n = 4 at phi = 0: the opposite spoke stands upright.
    assert float(standing_spoke_deviation_rad(0.0, 4)) == pytest.approx(0.0, abs=1e-12)


@given(phi=angles, half=st.integers(min_value=1, max_value=6))
@settings(max_examples=100, deadline=None)
def test_printed_eq_3_28_holds_for_odd_n_only(phi: float, half: int) -> None:
    odd = 2 * half + 1
    printed = float(standing_spoke_angle_rad(phi, odd, variant="thesis"))
    physical = float(standing_spoke_angle_rad(phi, odd, variant="physical"))
    v = 2.0 * math.pi / odd
    # Equal modulo rounding at the period boundary (where either may wrap).
    diff = (printed - physical) % v
    assert min(diff, v - diff) == pytest.approx(0.0, abs=1e-9)
    even = 2 * half
    v = 2.0 * math.pi / even
    printed = float(standing_spoke_angle_rad(phi, even, variant="thesis"))
    physical = float(standing_spoke_angle_rad(phi, even, variant="physical"))
    # For even n the printed form is half a spoke period off.
    assert (printed - physical) % v == pytest.approx(v / 2.0, abs=1e-9)


def test_standing_spoke_angle_is_pi_plus_psi() -> None:
    phi = np.linspace(-7.0, 7.0, 101)
    for n in (3, 4):
        np.testing.assert_allclose(
            standing_spoke_angle_rad(phi, n), math.pi + standing_spoke_deviation_rad(phi, n)
        )


def test_bad_spoke_count_and_variant() -> None:
    with pytest.raises(ParameterError, match="spoke_count"):
        standing_spoke_deviation_rad(0.0, 1)
    with pytest.raises(ParameterError, match="variant"):
        standing_spoke_angle_rad(0.0, 3, variant="dymola")


def test_contact_vector_and_distance() -> None:
    # eq. 3.26 at phi = pi (standing on the foot): straight down, l + r.
    a, b = contact_vector_m(math.pi, GEOMETRY)
    assert float(a) == pytest.approx(0.0, abs=1e-15)
    assert float(b) == pytest.approx(-(L + R))
    assert float(contact_distance_m(math.pi, GEOMETRY)) == pytest.approx(L + R)
    # phi = 240 deg (fig. 3.5): [-l sin, l cos - r].
    phi = math.radians(240.0)
    a, b = contact_vector_m(phi, GEOMETRY)
    assert float(a) == pytest.approx(-L * math.sin(phi))
    assert float(b) == pytest.approx(L * math.cos(phi) - R)
    # eq. 3.27; law of cosines: c^2 = l^2 + r^2 - 2 l r cos(phi).
    phi_arr = np.linspace(0.0, 2.0 * math.pi, 37)
    np.testing.assert_allclose(
        contact_distance_m(phi_arr, GEOMETRY) ** 2,
        L**2 + R**2 - 2.0 * L * R * np.cos(phi_arr),
    )


def test_axle_height_on_flat_ground() -> None:
    for n in (3, 5):
        geometry = replace(GEOMETRY, spoke_count=n)
        v = 2.0 * math.pi / n
        # Highest, l + r, with the foot upright; l cos(pi/n) + r at a touchdown.
        assert float(axle_height_m(math.pi, geometry)) == pytest.approx(L + R)
        touchdown = math.pi - v / 2.0
        assert float(axle_height_m(touchdown, geometry)) == pytest.approx(
            L * math.cos(math.pi / n) + R
        )
        # Continuous across the touchdown (the load passes from one foot to the next).
        eps = 1e-9
        below = float(axle_height_m(touchdown - eps, geometry))
        above = float(axle_height_m(touchdown + eps, geometry))
        assert below == pytest.approx(above, abs=1e-9)
        # The lowest foot carries the wheel: the axle is at the largest foot height.
        phi = np.linspace(0.0, 4.0 * math.pi, 401)
        feet = [L * np.cos(phi + k * v - math.pi) + R for k in range(n)]
        np.testing.assert_allclose(axle_height_m(phi, geometry), np.max(feet, axis=0))
