"""The model's current terms for one wheel, split so that scale, offset and friction can be fit.

A recording's current is modelled as (scale ``g`` and offset ``o`` unknown, ERRATA scale check)

``I = o + g I_inertia + k_c tanh(w / w_s) + k_v w + z g I_gravity``

with ``I_inertia`` the model's free-wheel current without friction, ``I_gravity = I_c - I_f``
the model's contact-minus-free current (eq. 3.29-3.31 via :func:`rimless.model.expected_currents`),
``z`` the contact state and ``k_c``, ``k_v`` Coulomb and viscous friction in current units.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from rimless._typing import ArrayLike, FloatArray
from rimless.model import DEFAULT_VELOCITY_SCALE_RAD_S, expected_currents
from rimless.model.drive import expected_currents_and_sign
from rimless.params import Params

__all__ = [
    "friction_terms",
    "gravity_shape",
    "model_terms",
    "model_terms_columns",
    "model_terms_columns_and_sign",
    "spoke_deviation_rad",
    "wheel_load_kg",
    "wheel_loads_kg",
]


def wheel_load_kg(params: Params, motor_id: str) -> float:
    """The wheel's load from the parameter set; the mean load for an unknown id."""
    loads = params.rover.wheel_load_kg
    if motor_id in loads:
        return float(loads[motor_id])
    return float(np.mean(list(loads.values()))) if loads else 0.0


def wheel_loads_kg(params: Params, motor_ids: Sequence[str]) -> FloatArray:
    """:func:`wheel_load_kg` of each motor, shape (motors,)."""
    return np.array([wheel_load_kg(params, m) for m in motor_ids], dtype=np.float64)


def spoke_deviation_rad(phi: ArrayLike, spoke_count: int) -> FloatArray:
    """psi = ((phi - pi + pi/n) mod 2pi/n) - pi/n (docs/architecture.md), in [-pi/n, pi/n)."""
    period = 2.0 * math.pi / spoke_count
    x = np.mod(np.asarray(phi, dtype=np.float64) - math.pi + math.pi / spoke_count, period)
    return np.asarray(x - math.pi / spoke_count, dtype=np.float64)


def gravity_shape(psi: ArrayLike, spoke_count: int) -> FloatArray:
    """Normalised gravity-torque shape s = -sin(psi) / sin(pi/n): +1 at touchdown, 0 upright."""
    return np.asarray(
        -np.sin(np.asarray(psi, dtype=np.float64)) / math.sin(math.pi / spoke_count),
        dtype=np.float64,
    )


def model_terms(
    params: Params,
    motor_id: str,
    *,
    angle_rad: ArrayLike,
    velocity_rad_s: ArrayLike,
    acceleration_rad_s2: ArrayLike,
    variant: str = "physical",
) -> tuple[FloatArray, FloatArray]:
    """``(I_inertia, I_gravity)`` of the model at scale 1 (A), see the module docstring."""
    load = wheel_load_kg(params, motor_id)
    ec = expected_currents(
        params,
        angle_rad=angle_rad,
        velocity_rad_s=velocity_rad_s,
        acceleration_rad_s2=acceleration_rad_s2,
        wheel_load_kg=load,
        variant=variant,
        **(
            {"coulomb_friction_nm": 0.0, "viscous_friction_nm_s_per_rad": 0.0}
            if variant == "physical"
            else {}
        ),
    )
    return ec.free_a, np.asarray(ec.contact_a - ec.free_a, dtype=np.float64)


def model_terms_columns(
    params: Params,
    motor_ids: Sequence[str],
    *,
    angle_rad: ArrayLike,
    velocity_rad_s: ArrayLike,
    acceleration_rad_s2: ArrayLike,
    variant: str = "physical",
) -> tuple[FloatArray, FloatArray]:
    """:func:`model_terms` of every motor at once: inputs and results (samples, motors).

    One call of :func:`rimless.model.expected_currents` with the wheel loads broadcast along
    the last axis; column ``j`` is bit for bit ``model_terms`` of ``motor_ids[j]``.
    """
    inertia, gravity, _ = model_terms_columns_and_sign(
        params,
        motor_ids,
        angle_rad=angle_rad,
        velocity_rad_s=velocity_rad_s,
        acceleration_rad_s2=acceleration_rad_s2,
        variant=variant,
    )
    return inertia, gravity


def model_terms_columns_and_sign(
    params: Params,
    motor_ids: Sequence[str],
    *,
    angle_rad: ArrayLike,
    velocity_rad_s: ArrayLike,
    acceleration_rad_s2: ArrayLike,
    variant: str = "physical",
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """:func:`model_terms_columns` and the friction regressor ``tanh(w / w_s)`` of
    :func:`friction_terms` (the model's own smooth sign where it has one: the same values)."""
    ec, sign = expected_currents_and_sign(
        params,
        angle_rad=angle_rad,
        velocity_rad_s=velocity_rad_s,
        acceleration_rad_s2=acceleration_rad_s2,
        wheel_load_kg=wheel_loads_kg(params, motor_ids),
        variant=variant,
        **(
            {"coulomb_friction_nm": 0.0, "viscous_friction_nm_s_per_rad": 0.0}
            if variant == "physical"
            else {}
        ),
    )
    if sign is None:
        sign = friction_terms(velocity_rad_s)[0]
    gravity = (
        np.subtract(ec.contact_a, ec.free_a, out=ec.contact_a)
        if ec.contact_a.ndim
        else (np.asarray(ec.contact_a - ec.free_a, dtype=np.float64))
    )
    return ec.free_a, gravity, sign


def friction_terms(velocity_rad_s: ArrayLike) -> tuple[FloatArray, FloatArray]:
    """The friction regressors ``(tanh(w / w_s), w)`` (w_s as in the model)."""
    w = np.asarray(velocity_rad_s, dtype=np.float64)
    return np.tanh(w / DEFAULT_VELOCITY_SCALE_RAD_S), w
