"""Expected motor currents of one wheel, free-running and in ground contact.

Two variants (see :mod:`rimless.model.variants` and ``docs/model.md``):

``"physical"`` (default). With wheel angle ``phi``, velocity ``w = phi'`` and acceleration
``a = phi''``, gear ratio ``iota``, gearbox efficiency ``eta``, rotor + gearbox inertia
``J_r = J_M + J_GB`` (on the motor shaft) and wheel inertia ``J_W``:

- torque at the wheel: ``tau_w = J_W a`` free, ``tau_w = J_W a + M_g`` in contact;
- through the gearbox, in the direction of power flow (ERRATA 6): ``tau_w / (iota eta)`` when
  the motor drives the wheel (``tau_w w >= 0``), ``tau_w eta / iota`` when the wheel drives the
  motor; the switch is blended as ``eta ** -(sign(tau_w) tanh(w / w_s))`` so the model is
  smooth in ``w`` at ``w = 0`` and the gearbox dissipates at every speed;
- on the motor shaft: ``J_r iota a`` (rotor and gearbox inertia, not through the efficiency),
  Coulomb friction ``tau_c tanh(w / w_s)`` (``tau_c = k_t I_0``) and viscous friction
  ``b iota w``;
- winding current ``I = tau_m / k_t`` (ERRATA 7).

The inertia this puts at the wheel is ``J_W + iota^2 J_r`` (ERRATA 5).

``"thesis"``: eq. 3.10-3.21 and 3.28-3.31 exactly as printed, with the parameter values of the
parameter set (ERRATA 4 corrects the inertias there, not here).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Final

import numpy as np

from rimless._typing import ArrayLike, FloatArray
from rimless.errors import ParameterError
from rimless.model.gravity import gravity_torque_nm
from rimless.model.inertia import wheel_inertia
from rimless.model.variants import DEFAULT_VARIANT, Variant, check_variant
from rimless.params import Params

__all__ = [
    "DEFAULT_PHI_MIN_RAD",
    "DEFAULT_VELOCITY_SCALE_RAD_S",
    "ExpectedCurrents",
    "expected_currents",
    "expected_currents_and_sign",
    "inertia_at_motor_kg_m2",
    "inertia_at_wheel_kg_m2",
    "physical_motor_torques_nm",
]

#: Wheel speed over which the smooth sign ``tanh(w / w_s)`` of the physical variant's Coulomb
#: friction and power-flow direction turns from -1 to +1, rad/s. 0.02 rad/s (1.3 rad/s at the
#: motor through 66:1) is 1 % of the thesis's 2 rad/s drive speed: at 0.06 rad/s the sign is
#: 0.995, so every driving sample sees the full friction, while velocity noise around a
#: standstill does not flip the model between the two signs (no chatter).
DEFAULT_VELOCITY_SCALE_RAD_S: Final = 0.02

#: Smallest |phi| the thesis variant divides by in its friction term (eq. 3.14, 3.17), rad.
#: The printed term ``(1 - eta)/2 phi'^2 / phi`` is infinite at ``phi = 0`` (ERRATA 6); the
#: denominator is taken as ``sign(phi) max(|phi|, phi_min)`` (``sign(0) = +1``), which keeps
#: the printed value wherever ``|phi| >= phi_min`` and its sign everywhere and is finite, so
#: a filter downstream is never fed ``inf`` or ``nan``. 0.01 rad (0.6 deg) is below a 50th of a
#: spoke period for any n <= 6, so it changes only the first few samples of a recording.
DEFAULT_PHI_MIN_RAD: Final = 0.01


@dataclass(frozen=True, slots=True)
class ExpectedCurrents:
    """Expected currents and torques of one wheel, one value per input sample.

    Attributes:
        variant: the model variant that computed them.
        free_a: expected current of the free-running wheel, I_f, A.
        contact_a: expected current in ground contact, I_c, A.
        gravity_torque_nm: gravity torque at the wheel, M_g, N m.
        free_motor_torque_nm: motor torque of the free wheel, N m (thesis: M_des_f, eq. 3.17,
            which eq. 3.19 multiplies by the motor speed).
        contact_motor_torque_nm: motor torque in contact, N m (thesis: M_des_c, eq. 3.30).
    """

    variant: Variant
    free_a: FloatArray
    contact_a: FloatArray
    gravity_torque_nm: FloatArray
    free_motor_torque_nm: FloatArray
    contact_motor_torque_nm: FloatArray


def inertia_at_wheel_kg_m2(params: Params, *, variant: str = DEFAULT_VARIANT) -> float:
    """Inertia of wheel, gearbox and rotor as seen at the wheel, kg m^2.

    physical: ``J_W + iota^2 (J_GB + J_M)`` (ERRATA 5). thesis: ``J_tot = iota (J_W / iota +
    J_GB + J_M)`` (eq. 3.16 as printed).
    """
    kind = check_variant(variant)
    d = params.drive
    j_w = wheel_inertia(params.geometry, params.masses, variant=kind).wheel_inertia_kg_m2
    j_r = d.gearbox_inertia_kg_m2 + d.motor_inertia_kg_m2
    if kind == "thesis":
        return d.gear_ratio * (j_w / d.gear_ratio + j_r)  # (3.16)
    return j_w + d.gear_ratio**2 * j_r


def inertia_at_motor_kg_m2(params: Params, *, variant: str = DEFAULT_VARIANT) -> float:
    """Inertia of wheel, gearbox and rotor as seen at the motor shaft, kg m^2.

    physical: ``J_W / iota^2 + J_GB + J_M`` (ERRATA 5). thesis: ``J_tot`` again, because eq.
    3.17 gives the motor torque (eq. 3.19 multiplies it by the motor speed) as
    ``J_tot iota phi_W'' = J_tot phi_M''``.
    """
    kind = check_variant(variant)
    d = params.drive
    if kind == "thesis":
        return inertia_at_wheel_kg_m2(params, variant="thesis")
    j_w = wheel_inertia(params.geometry, params.masses, variant=kind).wheel_inertia_kg_m2
    return j_w / d.gear_ratio**2 + d.gearbox_inertia_kg_m2 + d.motor_inertia_kg_m2


def _f64(x: ArrayLike) -> FloatArray:
    return np.asarray(x, dtype=np.float64)


def _inputs(
    angle_rad: ArrayLike,
    velocity_rad_s: ArrayLike,
    acceleration_rad_s2: ArrayLike,
    wheel_load_kg: ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    arrays = [
        np.asarray(x, dtype=np.float64)
        for x in (angle_rad, velocity_rad_s, acceleration_rad_s2, wheel_load_kg)
    ]
    try:
        phi, w, a, m = np.broadcast_arrays(*arrays)
    except ValueError:
        shapes = ", ".join(
            f"{name} {arr.shape}"
            for name, arr in zip(
                ("angle_rad", "velocity_rad_s", "acceleration_rad_s2", "wheel_load_kg"),
                arrays,
                strict=True,
            )
        )
        raise ParameterError(f"expected_currents: inputs of different shapes: {shapes}") from None
    if np.any(arrays[3] < 0):
        raise ParameterError("wheel_load_kg: must be >= 0")
    return phi, w, a, m


def physical_motor_torques_nm(
    params: Params,
    *,
    j_w: float,
    m_g: FloatArray,
    velocity_rad_s: FloatArray,
    acceleration_rad_s2: FloatArray,
    coulomb_friction_nm: float,
    viscous_friction_nm_s_per_rad: float,
    velocity_scale_rad_s: float,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The physical variant's free and contact motor torques and the smooth sign, N m.

    The arithmetic of :func:`expected_currents` (physical) on already checked inputs of one
    shape: wheel inertia ``j_w`` (kg m^2), gravity torque ``m_g`` (N m). Returns ``(tau_f,
    tau_c, tanh(w / w_s))``; the sign is returned so that callers needing the friction
    regressor do not compute it again. Friction terms that are exactly 0 are skipped (adding
    them changes no value).
    """
    d = params.drive
    iota = d.gear_ratio
    w = velocity_rad_s
    a = acceleration_rad_s2
    s = np.tanh(w / velocity_scale_rad_s)  # smooth sign of the velocity
    # -sigma log(eta) = sign(tau_w) (s (-log eta)): multiplying by sign(tau_w) in {-1, 0, 1}
    # is exact, so this is bit for bit the blend below computed per call
    nu = s * -np.log(d.gearbox_efficiency)

    def through_gearbox(tau_w: FloatArray) -> FloatArray:
        # tau_w / (iota eta) when tau_w w >= 0, tau_w eta / iota when tau_w w < 0 (ERRATA 6),
        # blended as eta**(-sigma) with sigma = sign(tau_w) tanh(w / w_s) in (-1, 1): equal to
        # 1/eta or eta once |w| >> w_s, 1 at w = 0, never below 1 when the motor drives and
        # never above it when it is driven, so the gearbox never creates energy.
        blend = np.sign(tau_w, out=np.empty(np.shape(tau_w)))
        blend *= nu
        np.exp(blend, out=blend)
        blend *= tau_w
        blend /= iota
        return blend

    motor_side = ((d.gearbox_inertia_kg_m2 + d.motor_inertia_kg_m2) * iota) * a
    if coulomb_friction_nm != 0.0:
        motor_side += coulomb_friction_nm * s
    if viscous_friction_nm_s_per_rad != 0.0:
        motor_side += (viscous_friction_nm_s_per_rad * iota) * w
    inertial = j_w * a
    tau_f = through_gearbox(inertial)
    tau_f += motor_side
    inertial += m_g
    tau_c = through_gearbox(inertial)
    tau_c += motor_side
    return tau_f, tau_c, s


def expected_currents(
    params: Params,
    *,
    angle_rad: ArrayLike,
    velocity_rad_s: ArrayLike,
    acceleration_rad_s2: ArrayLike,
    wheel_load_kg: ArrayLike,
    variant: str = DEFAULT_VARIANT,
    coulomb_friction_nm: float | None = None,
    viscous_friction_nm_s_per_rad: float | None = None,
    velocity_scale_rad_s: float = DEFAULT_VELOCITY_SCALE_RAD_S,
    phi_min_rad: float = DEFAULT_PHI_MIN_RAD,
) -> ExpectedCurrents:
    """Expected free-wheel and contact currents I_f, I_c of one wheel (thesis eq. 3.10-3.31).

    Args:
        params: the parameter set (geometry, masses, drive chain, gravity).
        angle_rad: wheel angle phi in the model's convention (docs/architecture.md), rad.
        velocity_rad_s: wheel velocity phi', rad/s.
        acceleration_rad_s2: wheel acceleration phi'', rad/s^2.
        wheel_load_kg: the rover mass this wheel carries, kg (``params.rover.wheel_load_kg``).
        variant: ``"physical"`` (default) or ``"thesis"`` (see the module docstring).
        coulomb_friction_nm: motor-side Coulomb friction, N m; default
            ``params.drive.coulomb_friction_nm`` (``k_t I_0``). Physical variant only.
        viscous_friction_nm_s_per_rad: motor-side viscous friction per motor rad/s,
            N m s/rad; default ``params.drive.viscous_friction_nm_s_per_rad``. Physical only.
        velocity_scale_rad_s: wheel speed of the smooth sign ``tanh(w / w_s)``, rad/s
            (:data:`DEFAULT_VELOCITY_SCALE_RAD_S`). Physical only.
        phi_min_rad: smallest |phi| the thesis's friction term divides by
            (:data:`DEFAULT_PHI_MIN_RAD`). Thesis only.

    The four array inputs broadcast against each other (scalars allowed); every result has
    their common shape. Positive currents and torques drive the wheel forward.
    """
    currents, _ = expected_currents_and_sign(
        params,
        angle_rad=angle_rad,
        velocity_rad_s=velocity_rad_s,
        acceleration_rad_s2=acceleration_rad_s2,
        wheel_load_kg=wheel_load_kg,
        variant=variant,
        coulomb_friction_nm=coulomb_friction_nm,
        viscous_friction_nm_s_per_rad=viscous_friction_nm_s_per_rad,
        velocity_scale_rad_s=velocity_scale_rad_s,
        phi_min_rad=phi_min_rad,
    )
    return currents


def expected_currents_and_sign(
    params: Params,
    *,
    angle_rad: ArrayLike,
    velocity_rad_s: ArrayLike,
    acceleration_rad_s2: ArrayLike,
    wheel_load_kg: ArrayLike,
    variant: str = DEFAULT_VARIANT,
    coulomb_friction_nm: float | None = None,
    viscous_friction_nm_s_per_rad: float | None = None,
    velocity_scale_rad_s: float = DEFAULT_VELOCITY_SCALE_RAD_S,
    phi_min_rad: float = DEFAULT_PHI_MIN_RAD,
) -> tuple[ExpectedCurrents, FloatArray | None]:
    """:func:`expected_currents` and, physical variant, its smooth sign ``tanh(w / w_s)``
    (``None`` for the thesis variant), so that friction regressors need not recompute it."""
    kind = check_variant(variant)
    phi, w, a, _ = _inputs(angle_rad, velocity_rad_s, acceleration_rad_s2, wheel_load_kg)
    d = params.drive
    iota = d.gear_ratio
    eta = d.gearbox_efficiency
    g = params.rover.gravity_m_s2
    j_w = wheel_inertia(params.geometry, params.masses, variant=kind).wheel_inertia_kg_m2
    # the load as given (not broadcast): the gravity torque's per-load factor is then computed
    # once per load, with the same values
    load = np.asarray(wheel_load_kg, dtype=np.float64)
    m_g = gravity_torque_nm(phi, params.geometry, wheel_load_kg=load, gravity_m_s2=g, variant=kind)
    if m_g.shape != phi.shape:
        m_g = np.broadcast_to(m_g, phi.shape).copy()

    if kind == "thesis":
        if not phi_min_rad > 0:
            raise ParameterError(f"phi_min_rad: must be > 0, got {phi_min_rad!r}")
        j_tot = inertia_at_wheel_kg_m2(params, variant="thesis")  # (3.16)
        den = np.where(phi >= 0, 1.0, -1.0) * np.maximum(np.abs(phi), phi_min_rad)
        m_f = j_tot * iota * (a + (1.0 - eta) / 2.0 * w**2 / den)  # (3.14), (3.17)
        m_c = m_f + m_g  # (3.30)
        scale = iota * w / (d.motor_efficiency * d.supply_voltage_v)
        thesis = ExpectedCurrents(
            variant=kind,
            free_a=_f64(m_f * scale),  # (3.19)-(3.21)
            contact_a=_f64(m_c * scale),  # (3.31)
            gravity_torque_nm=_f64(m_g),
            free_motor_torque_nm=_f64(m_f),
            contact_motor_torque_nm=_f64(m_c),
        )
        return thesis, None

    if not velocity_scale_rad_s > 0:
        raise ParameterError(f"velocity_scale_rad_s: must be > 0, got {velocity_scale_rad_s!r}")
    tau_c = d.coulomb_friction_nm if coulomb_friction_nm is None else coulomb_friction_nm
    visc = (
        d.viscous_friction_nm_s_per_rad
        if viscous_friction_nm_s_per_rad is None
        else viscous_friction_nm_s_per_rad
    )
    tau_f, tau_c_total, sign = physical_motor_torques_nm(
        params,
        j_w=j_w,
        m_g=m_g,
        velocity_rad_s=w,
        acceleration_rad_s2=a,
        coulomb_friction_nm=tau_c,
        viscous_friction_nm_s_per_rad=visc,
        velocity_scale_rad_s=velocity_scale_rad_s,
    )
    k_t = d.torque_constant_nm_per_a
    currents = ExpectedCurrents(
        variant=kind,
        free_a=_f64(tau_f / k_t),  # ERRATA 7: winding current
        contact_a=_f64(tau_c_total / k_t),
        gravity_torque_nm=_f64(m_g),
        free_motor_torque_nm=_f64(tau_f),
        contact_motor_torque_nm=_f64(tau_c_total),
    )
    return currents, _f64(sign)
