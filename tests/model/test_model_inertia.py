"""Wheel geometry and inertia (thesis eq. 3.1-3.9) against the thesis and a numerical oracle."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest
from scipy import integrate

from rimless.model import WheelInertia, regular_hexagon_area_m2, wheel_inertia
from rimless.params import WheelGeometry, WheelMasses, load_params

MM = 1e-3
MM2 = 1e-6


def _scout(variant: str = "thesis") -> WheelInertia:
    params = load_params()
    return wheel_inertia(params.geometry, params.masses, variant=variant)


def test_radii_and_areas_match_the_thesis() -> None:
    wi = _scout()
    # Thesis eq. 3.1-3.3, printed to 0.1 mm and 0.1 mm^2.
    assert wi.hub_area_m2 == pytest.approx(2584.7 * MM2, abs=0.05 * MM2)  # eq. 3.1
    assert wi.r_c1_m == pytest.approx(28.7 * MM, abs=0.05 * MM)  # eq. 3.1
    assert wi.r_c2_m == pytest.approx(152.5 * MM, abs=0.05 * MM)  # eq. 3.2
    assert wi.r_c2_m - wi.r_c1_m == pytest.approx(123.8 * MM, abs=0.05 * MM)  # eq. 3.2, r_c12
    assert wi.r_c3_m == pytest.approx(183.0 * MM, abs=0.05 * MM)  # eq. 3.3
    assert wi.area_c12_m2 == pytest.approx(70477.0 * MM2, abs=0.05 * MM2)  # eq. 3.2
    # eq. 3.3 prints 32147.0 mm^2; pi (183.0^2 - 152.5^2) = 32147.13 mm^2 exactly, so the
    # thesis dropped the decimal here: 1e-5 relative (0.3 mm^2) covers that.
    assert wi.area_c23_m2 == pytest.approx(32147.0 * MM2, rel=1e-5)


def test_inertias_match_the_thesis() -> None:
    wi = _scout("thesis")
    assert wi.variant == "thesis"
    # J2, J3 as ERRATA 1 corrects eq. 3.8 (2.2748e-3, 4.1443e-4), to half a unit of the last
    # printed digit.
    assert wi.j2_kg_m2 == pytest.approx(2.2748e-3, abs=0.5e-7)
    assert wi.j3_kg_m2 == pytest.approx(4.1443e-4, abs=0.5e-8)
    # J1 (eq. 3.8, 1.0194e-4) and J_W (eq. 3.9, 2.7911e-3): ours are 1.0185e-4 and 2.7910e-3.
    # The printed J1 needs a hub of 247.8 g with r_c1 = 28.68 mm, and the mean of table B.1 is
    # 247.6 g; both lie within the scales' 0.1 % tolerance (Protocol B), which carries 1:1
    # into an inertia proportional to the mass.
    assert wi.j1_kg_m2 == pytest.approx(1.0194e-4, rel=1e-3)
    assert wi.wheel_inertia_kg_m2 == pytest.approx(2.7911e-3, rel=1e-3)
    assert wi.wheel_inertia_kg_m2 == pytest.approx(wi.j1_kg_m2 + wi.j2_kg_m2 + wi.j3_kg_m2)


def test_wheel_mass_b1_b2() -> None:
    wi = _scout()
    # eq. B.1: m_M + 3 m_S + 3 m_F = 531.4 g (table B.1 means 247.6, 67.6, 27 g).
    assert wi.wheel_mass_kg == pytest.approx(0.5314, rel=1e-3)
    # eq. B.2: m_W_sum - m_W_real = -58.15 g with m_W_real = 589.55 g (table B.1 case 4).
    assert (wi.wheel_mass_kg - 0.58955) * 1e3 == pytest.approx(-58.15, abs=0.005)


def test_regular_hexagon_when_no_hub_area_is_given() -> None:
    params = load_params()
    geometry = replace(params.geometry, hub_area_m2=None)
    wi = wheel_inertia(geometry, params.masses)
    # ERRATA 3: a hexagon of inner diameter 55 mm has side 31.75 mm and area 2619.7 mm^2.
    side = 55.0 / math.sqrt(3.0)
    assert side == pytest.approx(31.75, abs=0.005)
    assert wi.hub_area_m2 == pytest.approx(3.0 * math.sqrt(3.0) / 2.0 * side**2 * MM2)
    assert wi.hub_area_m2 == pytest.approx(2619.7 * MM2, abs=0.05 * MM2)
    assert regular_hexagon_area_m2(0.055) == wi.hub_area_m2
    assert wi.r_c1_m == pytest.approx(math.sqrt(2619.7 * MM2 / math.pi), rel=1e-5)


def _integrated_inertia(mass_kg: float, r_in: float, r_out: float, width: float) -> float:
    """Eq. 3.4 by cubature: integral of |r_perp|^2 rho dV over a (hollow) cylinder."""
    area = math.pi * (r_out**2 - r_in**2)
    rho = mass_kg / (width * area)
    value, _ = integrate.tplquad(
        lambda r, theta, z: r**2 * rho * r,  # |r_perp|^2 rho, times the Jacobian r
        0.0,
        width,  # z
        0.0,
        2.0 * math.pi,  # theta
        r_in,
        r_out,  # r
    )
    return float(value)


@pytest.mark.parametrize(
    ("geometry", "masses"),
    [
        (load_params().geometry, load_params().masses),
        (
            WheelGeometry(
                spoke_count=5,
                hub_inner_diameter_m=0.07,
                spoke_length_m=0.2,
                foot_height_m=0.04,
                width_m=0.05,
            ),
            WheelMasses(hub_kg=0.4, spoke_kg=0.09, foot_kg=0.035),
        ),
        (
            WheelGeometry(
                spoke_count=2,
                hub_inner_diameter_m=0.03,
                spoke_length_m=0.1,
                foot_height_m=0.02,
                width_m=0.03,
                hub_area_m2=8e-4,
            ),
            WheelMasses(hub_kg=0.1, spoke_kg=0.05, foot_kg=0.01),
        ),
    ],
)
def test_inertias_equal_numerical_integration(geometry: WheelGeometry, masses: WheelMasses) -> None:
    wi = wheel_inertia(geometry, masses)  # the physical variant, the default
    assert wi.variant == "physical"
    n = geometry.spoke_count
    b = geometry.width_m
    j1 = _integrated_inertia(masses.hub_kg, 0.0, wi.r_c1_m, b)
    j2 = _integrated_inertia(n * masses.spoke_kg, wi.r_c1_m, wi.r_c2_m, b)
    j3 = _integrated_inertia(n * masses.foot_kg, wi.r_c2_m, wi.r_c3_m, b)
    assert wi.j1_kg_m2 == pytest.approx(j1, rel=1e-9)
    assert wi.j2_kg_m2 == pytest.approx(j2, rel=1e-9)
    assert wi.j3_kg_m2 == pytest.approx(j3, rel=1e-9)
    assert wi.wheel_inertia_kg_m2 == pytest.approx(j1 + j2 + j3, rel=1e-9)


def test_thesis_formula_drops_the_inner_radius_term() -> None:
    # The thesis's m/2 (r_o^2 - r_i^2) (eq. 3.6 last step, 3.7, ERRATA 1) is the exact
    # m/2 (r_o^2 + r_i^2) of eq. 3.4 less m r_i^2: the same hub, different annuli.
    params = load_params()
    thesis = _scout("thesis")
    physical = _scout("physical")
    n = params.geometry.spoke_count
    assert physical.j1_kg_m2 == thesis.j1_kg_m2
    assert physical.j2_kg_m2 - thesis.j2_kg_m2 == pytest.approx(
        n * params.masses.spoke_kg * thesis.r_c1_m**2
    )
    assert physical.j3_kg_m2 - thesis.j3_kg_m2 == pytest.approx(
        n * params.masses.foot_kg * thesis.r_c2_m**2
    )
    assert physical.wheel_inertia_kg_m2 == pytest.approx(4.8416e-3, abs=0.5e-7)
    assert thesis.wheel_mass_kg == physical.wheel_mass_kg


def test_spoke_count_scales_spokes_and_feet_only() -> None:
    params = load_params()
    three = wheel_inertia(params.geometry, params.masses)
    six = wheel_inertia(replace(params.geometry, spoke_count=6), params.masses)
    assert wheel_inertia(params.geometry, params.masses, variant="thesis").r_c3_m == three.r_c3_m
    assert six.j1_kg_m2 == three.j1_kg_m2
    assert six.j2_kg_m2 == pytest.approx(2.0 * three.j2_kg_m2)
    assert six.j3_kg_m2 == pytest.approx(2.0 * three.j3_kg_m2)
