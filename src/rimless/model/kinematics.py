"""Where a rimless wheel touches flat ground: contact vector, standing spoke, axle height.

Angle convention (docs/architecture.md, thesis sect. 3.3.1 and fig. 3.5): ``phi = 0`` when the
reference foot points straight up, ``phi = pi`` when the wheel stands on it, positive rotation
drives the rover forward; with ``n`` spokes the spokes point at ``phi + k 2 pi / n``. The
standing spoke's angle from the downward vertical is

    psi = ((phi - pi + pi/n) mod 2 pi/n) - pi/n,    in [-pi/n, pi/n),

so a touchdown on flat ground happens at ``psi = -pi/n`` and the foot stands upright at
``psi = 0``. In the thesis's own measure (eq. 3.28) the standing spoke's angle is
``v_S = pi + psi``, in ``[pi - v/2, pi + v/2)`` with ``v = 2 pi / n``.
"""

from __future__ import annotations

import numpy as np

from rimless._typing import ArrayLike, FloatArray
from rimless.errors import ParameterError
from rimless.model.variants import DEFAULT_VARIANT, check_variant
from rimless.params import WheelGeometry

__all__ = [
    "axle_height_m",
    "contact_distance_m",
    "contact_vector_m",
    "standing_spoke_angle_rad",
    "standing_spoke_deviation_rad",
]


def _periods(phi: ArrayLike, spoke_count: int, *, shift: float) -> FloatArray:
    """``(phi / v - shift) mod 1`` in ``[0, 1)``, with ``v = 2 pi / n``.

    Working in units of spoke periods keeps exact landmarks exact: ``phi = 0`` is a period
    start for odd ``n`` and ``shift = 0``, where ``np.mod(phi - pi + pi/n, v)`` would land a
    rounding error away, on the wrong side of the jump.
    """
    u = np.asarray(np.asarray(phi, dtype=np.float64) / (2.0 * np.pi / spoke_count))
    if shift != 0.0:
        u = np.asarray(u - shift)
    # u mod 1, cheaper than np.mod (the divisor is 1); in place on the fresh array u
    m = np.subtract(u, np.floor(u), out=u) if u.ndim else np.asarray(u - np.floor(u))
    m[m >= 1.0] -= 1.0  # u - floor(u) can round to 1 for tiny negative u
    return m


def _spoke_count(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
        raise ParameterError(f"spoke_count: must be an integer >= 2, got {n!r}")
    return int(n)


def standing_spoke_deviation_rad(phi: ArrayLike, spoke_count: int) -> FloatArray:
    """Angle psi of the standing spoke from the downward vertical, in ``[-pi/n, pi/n)``, rad.

    ``psi = ((phi - pi + pi/n) mod 2pi/n) - pi/n`` (docs/architecture.md): ``-pi/n`` at a
    touchdown on flat ground, ``0`` when the foot stands upright, rising with ``phi``.
    """
    n = _spoke_count(spoke_count)
    # phi - pi + pi/n is phi less (n - 1)/2 spoke periods: a whole number of them for odd n.
    shift = 0.5 * ((n - 1) % 2)
    psi = _periods(phi, n, shift=shift)
    if not psi.ndim:
        return np.asarray((2.0 * np.pi / n) * psi - np.pi / n, dtype=np.float64)
    psi *= 2.0 * np.pi / n
    psi -= np.pi / n
    return psi


def standing_spoke_angle_rad(
    phi: ArrayLike, spoke_count: int, *, variant: str = DEFAULT_VARIANT
) -> FloatArray:
    """Angle v_S of the standing spoke in the wheel-angle measure (thesis eq. 3.28), rad.

    ``variant="thesis"``: eq. 3.28 as printed, ``v_S = pi - v/2 + (phi mod v)`` with
    ``v = 2 pi / n``. ``variant="physical"``: ``v_S = pi + psi`` with psi from
    :func:`standing_spoke_deviation_rad`. The two agree for odd ``n`` (then ``pi - pi/n`` is a
    multiple of ``v``); for even ``n`` the printed form is off by half a spoke period, because
    at ``phi = 0`` the spoke opposite the reference foot stands upright instead of touching down.
    """
    n = _spoke_count(spoke_count)
    if check_variant(variant) == "thesis":
        v = 2.0 * np.pi / n
        return np.pi - v / 2.0 + v * _periods(phi, n, shift=0.0)  # (3.28)
    return np.pi + standing_spoke_deviation_rad(phi, n)


def contact_vector_m(phi: ArrayLike, geometry: WheelGeometry) -> tuple[FloatArray, FloatArray]:
    """Axle-to-contact vector ``(x, z)`` of the foot at wheel angle ``phi`` (eq. 3.24-3.26), m.

    ``[-l sin(phi), l cos(phi) - r]`` with ``l`` the axle-to-foot-centre distance and ``r`` the
    foot radius: the lowest point of the semicircular foot whose spoke points at ``phi``.
    """
    x = np.asarray(phi, dtype=np.float64)
    ell = geometry.leg_length_m
    r = geometry.foot_radius_m
    return -ell * np.sin(x), ell * np.cos(x) - r  # (3.26)


def contact_distance_m(phi: ArrayLike, geometry: WheelGeometry) -> FloatArray:
    """Distance c(phi) from the axle to the contact point, |theta(phi)| (eq. 3.27), m."""
    a, b = contact_vector_m(phi, geometry)
    return np.asarray(np.hypot(a, b), dtype=np.float64)  # (3.27)


def axle_height_m(phi: ArrayLike, geometry: WheelGeometry) -> FloatArray:
    """Height of the axle above flat ground when the wheel stands on its lowest foot, m.

    ``h = l cos(psi) + r``: the foot is a semicircle of radius ``r`` about a point ``l`` from
    the axle, so the ground touches it straight below that point. ``h`` is continuous and
    periodic in ``2 pi / n``, highest (``l + r``) when the foot stands upright and with a kink
    at each touchdown, where the load passes from one foot to the next.
    """
    psi = standing_spoke_deviation_rad(phi, geometry.spoke_count)
    return geometry.leg_length_m * np.cos(psi) + geometry.foot_radius_m
