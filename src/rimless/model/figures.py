"""Headline figures of a drive chain: inertias, loads, peak gravity torque and its current."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Final

import numpy as np

from rimless.model.drive import expected_currents, inertia_at_motor_kg_m2, inertia_at_wheel_kg_m2
from rimless.model.gravity import gravity_torque_nm
from rimless.model.inertia import WheelInertia, wheel_inertia
from rimless.model.variants import DEFAULT_VARIANT, Variant, check_variant
from rimless.params import Params, load_distribution

__all__ = ["REFERENCE_VELOCITY_RAD_S", "DriveFigures", "drive_figures"]

#: Wheel speed of the thesis's model figures (sect. 5.1, fig. 5.1a: omega_W = 2 rad/s), rad/s.
REFERENCE_VELOCITY_RAD_S: Final = 2.0

_GRID_POINTS = 4096


def _frozen(mapping: Mapping[str, float]) -> Mapping[str, float]:
    return MappingProxyType(dict(mapping))


@dataclass(frozen=True, slots=True)
class DriveFigures:
    """The result of :func:`drive_figures`.

    Attributes:
        variant: the model variant the figures come from.
        inertia: radii, areas and inertias of the wheel (eq. 3.1-3.9).
        wheel_inertia_kg_m2: J_W, kg m^2 (eq. 3.9).
        inertia_at_wheel_kg_m2: wheel + gearbox + rotor seen at the wheel, kg m^2.
        inertia_at_motor_kg_m2: the same seen at the motor shaft, kg m^2.
        reference_velocity_rad_s: wheel speed the currents below are computed at, rad/s.
        load_fraction: wheel id -> Q_i (eq. B.5).
        wheel_load_kg: wheel id -> load carried by that wheel, kg (eq. B.6).
        peak_gravity_angle_rad: psi (from the downward vertical) where the gravity torque
            peaks, rad.
        peak_gravity_torque_nm: wheel id -> largest gravity torque at the wheel, N m.
        peak_gravity_current_a: wheel id -> current the peak gravity torque adds to the free
            wheel's, at the reference speed and zero acceleration, A.
    """

    variant: Variant
    inertia: WheelInertia
    wheel_inertia_kg_m2: float
    inertia_at_wheel_kg_m2: float
    inertia_at_motor_kg_m2: float
    reference_velocity_rad_s: float
    peak_gravity_angle_rad: float
    load_fraction: Mapping[str, float] = field(default_factory=dict)
    wheel_load_kg: Mapping[str, float] = field(default_factory=dict)
    peak_gravity_torque_nm: Mapping[str, float] = field(default_factory=dict)
    peak_gravity_current_a: Mapping[str, float] = field(default_factory=dict)


def drive_figures(
    params: Params,
    *,
    variant: str = DEFAULT_VARIANT,
    velocity_rad_s: float = REFERENCE_VELOCITY_RAD_S,
) -> DriveFigures:
    """Inertias, load per wheel, peak gravity torque and the current it needs per wheel.

    Load fractions and loads come from :func:`rimless.params.load_distribution` when the
    parameters carry a weighing (thesis appendix B); otherwise the loads are
    ``params.rover.wheel_load_kg`` and ``Q_i`` is their sum over each (the definition of B.5).
    The peak is searched over one spoke period (``psi`` in ``[-pi/n, pi/n)``); for the
    physical variant it lies at the touchdown, ``psi = -pi/n``: ``m g l sin(pi/n)``.
    """
    kind = check_variant(variant)
    inertia = wheel_inertia(params.geometry, params.masses, variant=kind)
    rover = params.rover
    if rover.weighing is not None:
        dist = load_distribution(rover.weighing)
        fraction = dict(dist.load_fraction)
        loads = dict(dist.wheel_load_kg)
    else:
        loads = dict(rover.wheel_load_kg)
        total = sum(loads.values())
        fraction = {w: total / m for w, m in loads.items()}

    n = params.geometry.spoke_count
    psi = -np.pi / n + np.arange(_GRID_POINTS) * (2.0 * np.pi / n / _GRID_POINTS)
    phi = np.pi + psi  # the wheel angle at which the reference foot stands at psi
    unit = gravity_torque_nm(
        phi, params.geometry, wheel_load_kg=1.0, gravity_m_s2=rover.gravity_m_s2, variant=kind
    )
    k = int(np.argmax(unit))
    peak_torque = {w: float(unit[k] * m) for w, m in loads.items()}
    peak_current: dict[str, float] = {}
    for wheel_id, m in loads.items():
        cur = expected_currents(
            params,
            angle_rad=phi[k],
            velocity_rad_s=velocity_rad_s,
            acceleration_rad_s2=0.0,
            wheel_load_kg=m,
            variant=kind,
        )
        peak_current[wheel_id] = float(cur.contact_a - cur.free_a)
    return DriveFigures(
        variant=kind,
        inertia=inertia,
        wheel_inertia_kg_m2=inertia.wheel_inertia_kg_m2,
        inertia_at_wheel_kg_m2=inertia_at_wheel_kg_m2(params, variant=kind),
        inertia_at_motor_kg_m2=inertia_at_motor_kg_m2(params, variant=kind),
        reference_velocity_rad_s=velocity_rad_s,
        peak_gravity_angle_rad=float(psi[k]),
        load_fraction=_frozen(fraction),
        wheel_load_kg=_frozen(loads),
        peak_gravity_torque_nm=_frozen(peak_torque),
        peak_gravity_current_a=_frozen(peak_current),
    )
