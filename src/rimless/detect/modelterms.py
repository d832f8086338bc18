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
from rimless.errors import ParameterError
from rimless.model import DEFAULT_VELOCITY_SCALE_RAD_S, expected_currents
from rimless.model.drive import expected_currents_and_sign
from rimless.model.inertia import wheel_inertia
from rimless.params import Params

__all__ = [
    "ColumnModel",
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


_COLUMN_BLOCK_ROWS = 4096  # rows per in-place pass of ColumnModel: six work arrays of
# 4096 x 6 float64 (192 KiB each) stay in the second-level cache


class ColumnModel:
    """The calibrated currents ``(I_f, I_c)`` of fixed motors, physical variant, in place.

    ``I_f = o + g I_inertia + k_c tanh(w / w_s) + k_v w`` and ``I_c = I_f + g I_gravity``
    (module docstring), per motor column, with ``(I_inertia, I_gravity)`` of
    :func:`model_terms_columns`: bit for bit what
    :func:`rimless.detect.calibration.calibrated_currents_columns` returns for the physical
    variant, the same operations in the same order, but with the per-motor constants computed
    once, written straight into the caller's arrays and evaluated in row blocks on a few reused
    work arrays (a fixed working set, smaller for fewer rows) instead of a dozen fresh
    full-size temporaries per call.

    Args:
        params: the rover.
        motor_ids: the motors (columns); their wheel loads come from ``params``.
        gain: ``g`` per motor.
        offset_a: ``o`` per motor, A.
        coulomb_a: ``k_c`` per motor, A (``gain * coulomb_friction_nm / k_t``).
        viscous_a_s_per_rad: ``k_v`` per motor, A s/rad
            (``gain * viscous_friction_nm_s_per_rad * iota / k_t``).
        block_rows: rows per in-place pass.
    """

    def __init__(
        self,
        params: Params,
        motor_ids: Sequence[str],
        *,
        gain: ArrayLike,
        offset_a: ArrayLike,
        coulomb_a: ArrayLike,
        viscous_a_s_per_rad: ArrayLike,
        block_rows: int = _COLUMN_BLOCK_ROWS,
    ) -> None:
        m = len(motor_ids)
        load = wheel_loads_kg(params, motor_ids)
        if np.any(load < 0):
            raise ParameterError("wheel_load_kg: must be >= 0")
        n = params.geometry.spoke_count
        if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 2:
            raise ParameterError(f"spoke_count: must be an integer >= 2, got {n!r}")
        n = int(n)
        d = params.drive
        self.motors = m
        self.block_rows = max(1, int(block_rows))
        # rimless.model.kinematics.standing_spoke_deviation_rad, in periods of 2 pi / n
        self._period = 2.0 * np.pi / n
        self._shift = 0.5 * ((n - 1) % 2)
        self._half_period = np.pi / n
        # rimless.model.gravity.gravity_torque_nm (physical): -m g l sin(psi)
        self._gravity = -load * params.rover.gravity_m_s2 * params.geometry.leg_length_m
        # rimless.model.drive.physical_motor_torques_nm with zero friction (model_terms)
        self._velocity_scale = DEFAULT_VELOCITY_SCALE_RAD_S
        self._log_eta = -np.log(d.gearbox_efficiency)
        self._iota = d.gear_ratio
        self._rotor = (d.gearbox_inertia_kg_m2 + d.motor_inertia_kg_m2) * d.gear_ratio
        self._wheel = wheel_inertia(params.geometry, params.masses).wheel_inertia_kg_m2
        self._k_t = d.torque_constant_nm_per_a
        self._gain = _per_motor(gain, m, "gain")
        self._offset = _per_motor(offset_a, m, "offset_a")
        self._k_c = _per_motor(coulomb_a, m, "coulomb_a")
        self._k_v = _per_motor(viscous_a_s_per_rad, m, "viscous_a_s_per_rad")
        self._work: list[FloatArray] = []
        self._mask = np.empty((0, m), dtype=bool)
        self._tiles: list[FloatArray] = []
        self._angle_vec: FloatArray | None = None
        self._angle_tile = np.empty((0, m))

    def _buffers(self, rows: int) -> tuple[list[FloatArray], np.ndarray, list[FloatArray]]:
        """Work arrays, mask and the per-motor constants repeated down ``rows`` rows (numpy
        multiplies same-shape arrays several times faster than it broadcasts a vector along
        a short last axis; the values are the same)."""
        if not self._work or self._work[0].shape[0] < rows:
            self._work = [np.empty((rows, self.motors)) for _ in range(6)]
            self._mask = np.empty((rows, self.motors), dtype=bool)
            consts = (self._gravity, self._gain, self._offset, self._k_c, self._k_v)
            self._tiles = [np.tile(c, (rows, 1)) for c in consts]
            self._angle_vec = None
        tiles = [t[:rows] for t in self._tiles]
        return [w[:rows] for w in self._work], self._mask[:rows], tiles

    def _angle_offset(self, offset: FloatArray, rows: int) -> FloatArray:
        vec = np.asarray(offset, dtype=np.float64)
        if vec.shape != (self.motors,):
            raise ValueError(f"angle_offset_rad: shape {vec.shape}, expected ({self.motors},)")
        if (
            self._angle_vec is None
            or self._angle_tile.shape[0] < rows
            or not np.array_equal(self._angle_vec, vec)
        ):
            self._angle_vec = vec.copy()
            self._angle_tile = np.tile(vec, (max(rows, self._work[0].shape[0]), 1))
        return self._angle_tile[:rows]

    def evaluate(
        self,
        angle_rad: FloatArray,
        velocity_rad_s: FloatArray,
        acceleration_rad_s2: FloatArray,
        *,
        free_out: FloatArray,
        contact_out: FloatArray,
        angle_offset_rad: FloatArray | None = None,
        block_rows: int | None = None,
    ) -> None:
        """Write ``(I_f, I_c)`` of the rows into ``free_out`` and ``contact_out``.

        Every array is ``(rows, motors)``; the model's angle is ``angle_rad +
        angle_offset_rad`` (per motor; e.g. the calibration's angle references), added as
        :class:`~rimless.detect.thesis.ThesisFrontEnd` does before the model. ``block_rows``
        (default: the constructor's) bounds the rows per pass, and so the work arrays.
        """
        rows = velocity_rad_s.shape[0]
        for name, arr in (
            ("angle_rad", angle_rad),
            ("velocity_rad_s", velocity_rad_s),
            ("acceleration_rad_s2", acceleration_rad_s2),
            ("free_out", free_out),
            ("contact_out", contact_out),
        ):
            if arr.shape != (rows, self.motors):
                raise ValueError(f"{name}: shape {arr.shape}, expected {(rows, self.motors)}")
        step = self.block_rows if block_rows is None else max(1, int(block_rows))
        for a in range(0, rows, step):
            b = min(rows, a + step)
            self._block(
                angle_rad[a:b],
                velocity_rad_s[a:b],
                acceleration_rad_s2[a:b],
                free_out[a:b],
                contact_out[a:b],
                angle_offset_rad,
            )

    def _block(
        self,
        phi: FloatArray,
        w: FloatArray,
        acc: FloatArray,
        free: FloatArray,
        contact: FloatArray,
        offset: FloatArray | None,
    ) -> None:
        rows = w.shape[0]
        (u, t, s, rotor, inertial, tau), mask, tiles = self._buffers(rows)
        gravity_c, gain, offset_a, k_c, k_v = tiles
        # psi = ((phi / v - shift) mod 1) v - pi / n (kinematics._periods and
        # standing_spoke_deviation_rad), then M_g = -m g l sin(psi) (gravity_torque_nm)
        if offset is None:
            np.copyto(u, phi)
        else:
            np.add(phi, self._angle_offset(offset, rows), out=u)
        np.divide(u, self._period, out=u)
        if self._shift != 0.0:
            np.subtract(u, self._shift, out=u)
        np.floor(u, out=t)
        np.subtract(u, t, out=u)
        np.greater_equal(u, 1.0, out=mask)
        if mask.any():
            u[mask] -= 1.0
        np.multiply(u, self._period, out=u)
        np.subtract(u, self._half_period, out=u)
        np.sin(u, out=u)
        m_g = np.multiply(gravity_c, u, out=u)
        # physical_motor_torques_nm (drive.py), friction 0
        np.divide(w, self._velocity_scale, out=s)
        np.tanh(s, out=s)
        nu = np.multiply(s, self._log_eta, out=t)
        np.multiply(self._rotor, acc, out=rotor)
        np.multiply(self._wheel, acc, out=inertial)
        tau_f = self._through_gearbox(inertial, nu, out=tau)
        tau_f += rotor
        inertial += m_g
        tau_c = self._through_gearbox(inertial, nu, out=u)
        tau_c += rotor
        # expected_currents_and_sign: I = tau / k_t; model_terms: I_gravity = I_c - I_f
        np.divide(tau_f, self._k_t, out=tau_f)
        np.divide(tau_c, self._k_t, out=tau_c)
        gravity = np.subtract(tau_c, tau_f, out=tau_c)
        # calibrated_currents_columns: offset + gain I_inertia + k_c sgn + k_v w, left to right
        np.multiply(gain, tau_f, out=free)
        free += offset_a
        free += np.multiply(k_c, s, out=t)
        free += np.multiply(k_v, w, out=t)
        np.multiply(gain, gravity, out=contact)
        contact += free

    def _through_gearbox(self, tau_w: FloatArray, nu: FloatArray, *, out: FloatArray) -> FloatArray:
        """``exp(sign(tau_w) nu) tau_w / iota`` (drive.physical_motor_torques_nm)."""
        np.sign(tau_w, out=out)
        out *= nu
        np.exp(out, out=out)
        out *= tau_w
        out /= self._iota
        return out


def _per_motor(x: ArrayLike, motors: int, name: str) -> FloatArray:
    arr = np.asarray(x, dtype=np.float64)
    if arr.shape != (motors,):
        raise ValueError(f"{name}: shape {arr.shape}, expected ({motors},)")
    return arr
