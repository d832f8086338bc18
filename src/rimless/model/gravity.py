"""Torque at the wheel that carries the wheel's share of the rover over its standing foot.

Sign: the torque the drive must deliver at the wheel, positive in the direction of positive
(forward) rotation. It is positive while the load is lifted (from a touchdown until the foot
stands upright) and negative while the load falls onto the next foot (thesis fig. 5.1a).
"""

from __future__ import annotations

import numpy as np

from rimless._typing import ArrayLike, FloatArray
from rimless.model.kinematics import (
    contact_vector_m,
    standing_spoke_angle_rad,
    standing_spoke_deviation_rad,
)
from rimless.model.variants import DEFAULT_VARIANT, check_variant
from rimless.params import WheelGeometry

__all__ = ["STANDARD_GRAVITY_M_S2", "gravity_torque_nm"]

#: Standard gravity, m/s^2 (thesis sect. 3.3.2 uses 9.81).
STANDARD_GRAVITY_M_S2 = 9.81


def gravity_torque_nm(
    phi: ArrayLike,
    geometry: WheelGeometry,
    *,
    wheel_load_kg: ArrayLike,
    gravity_m_s2: float = STANDARD_GRAVITY_M_S2,
    variant: str = DEFAULT_VARIANT,
) -> FloatArray:
    """Gravity torque at the wheel for a wheel load ``m`` at wheel angle ``phi``, N m.

    ``variant="physical"`` (ERRATA 8): the ground reaction ``m g`` acts straight below the
    standing foot's centre, whose horizontal offset from the axle is ``l sin(v_S)``, so
    ``M_g = m g l sin(v_S) = -m g l sin(psi)``. This equals ``m g dh/dphi`` for the axle height
    ``h = l cos(psi) + r`` (virtual work).

    ``variant="thesis"``: eq. 3.29 as printed, ``M_g = c(v_S) m g sin(atan2(b + r, a) - pi/2)``
    with ``(a, b)`` the contact vector of eq. 3.26 at the printed ``v_S`` of eq. 3.28 and
    ``c`` its length (eq. 3.27). For odd ``n`` this is ``-c(v_S) m g sin(psi)``: the lever arm
    is the axle-to-contact distance instead of the horizontal offset.
    """
    m = np.asarray(wheel_load_kg, dtype=np.float64)
    ell = geometry.leg_length_m
    if check_variant(variant) == "thesis":
        v_s = standing_spoke_angle_rad(phi, geometry.spoke_count, variant="thesis")  # (3.28)
        a, b = contact_vector_m(v_s, geometry)  # (3.26)
        c = np.hypot(a, b)  # (3.27)
        r = geometry.foot_radius_m
        return np.asarray(
            c * m * gravity_m_s2 * np.sin(np.arctan2(b + r, a) - np.pi / 2.0), dtype=np.float64
        )  # (3.29)
    psi = np.asarray(standing_spoke_deviation_rad(phi, geometry.spoke_count), dtype=np.float64)
    sin_psi = np.sin(psi, out=psi) if psi.ndim else np.sin(psi)
    return np.asarray(-m * gravity_m_s2 * ell * sin_psi, dtype=np.float64)
