"""Mass moment of inertia of a rimless wheel from three coaxial cylinders (thesis eq. 3.1-3.9).

The wheel is idealised (thesis sect. 3.2, fig. 3.2) as a full cylinder Z1 (the hub, a circle of
the hub's area), a hollow cylinder Z2 (the spokes, out to the foot centres) and a hollow cylinder
Z3 (the feet, out to the foot tips), each of uniform density. With ``n`` spokes and feet, Z2
carries ``n`` spoke masses and Z3 ``n`` foot masses (ERRATA 2).

Two variants of the hollow cylinders' inertia:

- ``"thesis"``: ``m/2 (r_o^2 - r_i^2)``, eq. 3.6/3.7 as printed and as ERRATA 1 restores the
  squares in eq. 3.8. Every inertia of the thesis (J2 = 2.2748e-3, J3 = 4.1443e-4, J_W =
  2.7911e-3 kg m^2) follows from it.
- ``"physical"`` (default): ``m/2 (r_o^2 + r_i^2)``, the exact value of eq. 3.4 for a uniform
  hollow cylinder. The last step of eq. 3.6 divides ``r_o^4 - r_i^4`` by ``r_o^2 - r_i^2``,
  which is ``r_o^2 + r_i^2``, not ``r_o^2 - r_i^2``; numerical integration of eq. 3.4 agrees
  with the plus sign (tests/model/test_model_inertia.py). For the hub (``r_i = 0``) the two
  agree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rimless.model.variants import DEFAULT_VARIANT, Variant, check_variant
from rimless.params import WheelGeometry, WheelMasses

__all__ = ["WheelInertia", "regular_hexagon_area_m2", "wheel_inertia"]


@dataclass(frozen=True, slots=True)
class WheelInertia:
    """Radii, areas and inertias of the three-cylinder wheel (thesis eq. 3.1-3.9).

    Attributes:
        variant: ``"thesis"`` (``m/2 (r_o^2 - r_i^2)``) or ``"physical"`` (``+``).
        hub_area_m2: hub cross-section A_H = A_c1, m^2 (eq. 3.1).
        r_c1_m: radius of the circle of the hub's area, sqrt(A_H / pi), m (eq. 3.1).
        r_c2_m: axle to a foot's centre, l_S + d_H / 2, m (eq. 3.2).
        r_c3_m: axle to a foot's tip, r_c2 + h_F, m (eq. 3.3).
        area_c12_m2: annulus between r_c1 and r_c2, pi (r_c2^2 - r_c1^2), m^2 (eq. 3.2).
        area_c23_m2: annulus between r_c2 and r_c3, pi (r_c3^2 - r_c2^2), m^2 (eq. 3.3).
        hub_mass_kg: mass of Z1 (the hub), kg.
        spokes_mass_kg: mass of Z2, n spokes, kg.
        feet_mass_kg: mass of Z3, n feet, kg.
        j1_kg_m2: hub inertia m_hub / 2 r_c1^2, kg m^2 (eq. 3.8).
        j2_kg_m2: spokes' inertia n m_spoke / 2 (r_c2^2 -+ r_c1^2), kg m^2 (eq. 3.8, ERRATA 1).
        j3_kg_m2: feet's inertia n m_foot / 2 (r_c3^2 -+ r_c2^2), kg m^2 (eq. 3.8, ERRATA 1).
        wheel_inertia_kg_m2: J_W = J1 + J2 + J3, kg m^2 (eq. 3.9).
    """

    variant: Variant
    hub_area_m2: float
    r_c1_m: float
    r_c2_m: float
    r_c3_m: float
    area_c12_m2: float
    area_c23_m2: float
    hub_mass_kg: float
    spokes_mass_kg: float
    feet_mass_kg: float
    j1_kg_m2: float
    j2_kg_m2: float
    j3_kg_m2: float
    wheel_inertia_kg_m2: float

    @property
    def wheel_mass_kg(self) -> float:
        """Mass of the idealised wheel, hub + n spokes + n feet, kg (eq. B.1)."""
        return self.hub_mass_kg + self.spokes_mass_kg + self.feet_mass_kg


def regular_hexagon_area_m2(inner_diameter_m: float) -> float:
    """Area of a regular hexagon of inner (across-flats) diameter d: sqrt(3)/2 d^2, m^2.

    Its side is d / sqrt(3). This is the area eq. 3.1 intends; the printed 2584.7 mm^2 for
    d_H = 55 mm is not it (2619.7 mm^2, ERRATA 3).
    """
    return math.sqrt(3.0) / 2.0 * inner_diameter_m**2


def wheel_inertia(
    geometry: WheelGeometry, masses: WheelMasses, *, variant: str = DEFAULT_VARIANT
) -> WheelInertia:
    """Radii, areas and mass moments of inertia of one wheel (thesis eq. 3.1-3.9).

    The hub's area is ``geometry.hub_area_m2``, or the regular hexagon of inner diameter d_H
    when that is ``None``. Any spoke count ``n`` works: Z2 and Z3 carry ``n`` spokes and feet.
    ``variant="thesis"`` reproduces the thesis's numbers, ``"physical"`` integrates eq. 3.4
    exactly (see the module docstring).
    """
    kind = check_variant(variant)
    sign = -1.0 if kind == "thesis" else 1.0
    n = geometry.spoke_count
    hub_area = (
        geometry.hub_area_m2
        if geometry.hub_area_m2 is not None
        else regular_hexagon_area_m2(geometry.hub_inner_diameter_m)
    )
    r1 = math.sqrt(hub_area / math.pi)  # (3.1)
    r2 = geometry.spoke_length_m + geometry.hub_inner_diameter_m / 2.0  # (3.2)
    r3 = r2 + geometry.foot_height_m  # (3.3)
    m1 = masses.hub_kg
    m2 = n * masses.spoke_kg
    m3 = n * masses.foot_kg
    j1 = m1 / 2.0 * r1**2  # (3.6)-(3.8), r_c0 = 0
    j2 = m2 / 2.0 * (r2**2 + sign * r1**2)  # (3.8) with the squares of (3.6), ERRATA 1
    j3 = m3 / 2.0 * (r3**2 + sign * r2**2)
    return WheelInertia(
        variant=kind,
        hub_area_m2=hub_area,
        r_c1_m=r1,
        r_c2_m=r2,
        r_c3_m=r3,
        area_c12_m2=math.pi * (r2**2 - r1**2),
        area_c23_m2=math.pi * (r3**2 - r2**2),
        hub_mass_kg=m1,
        spokes_mass_kg=m2,
        feet_mass_kg=m3,
        j1_kg_m2=j1,
        j2_kg_m2=j2,
        j3_kg_m2=j3,
        wheel_inertia_kg_m2=j1 + j2 + j3,  # (3.9)
    )
