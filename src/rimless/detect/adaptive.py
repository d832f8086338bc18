"""Online self-calibration of the thesis detectors: a short warm-up, then slow adaptation.

Issue 4: a detector without a calibration calibrates itself from the recording, online from
the first seconds and then adapting slowly. :class:`OnlineCalibrator` sits in the online front
end (:class:`~rimless.detect.thesis.ThesisFrontEnd`), after the streaming Savitzky-Golay
filters, and sees the same rows as the model: filtered current, position, velocity and
acceleration, ``delay`` samples late. Per wheel:

1. warm-up: the wheel's moving samples (enabled, ``|w| > 0.05`` rad/s) are kept until there
   are ``warmup_samples`` of them (:class:`~rimless.detect.thesis.ThesisSettings`: 100, 1 s at
   100 Hz) and the wheel has turned one spoke period ``2 pi / n`` (the gravity term's whole
   shape has been seen once); then :func:`~rimless.detect.calibration.fit_wheel` (the offline
   grid search for the angle reference, the contact alternation and the least-squares fit)
   runs on them. Until then the wheel's rows are not enabled (no contact is published) and its
   model currents are the filtered current itself.
2. adaptation (only when no calibration was given): every ``adapt_block_samples`` (50) the
   new moving samples join an exponentially forgotten least-squares fit of offset, friction,
   inertia and gravity gains (the design of :mod:`rimless.detect.calibration`, the contact
   state of each sample from the calibration in force: the closer of ``I_f`` and ``I_c``),
   whose past weighs half after ``adapt_half_life_samples`` (3000, 30 s at 100 Hz). The angle
   reference stays the warm-up's (an encoder's reference does not drift).

Updates happen at fixed sample indices (block ends counted from the first sample), from the
rows of whole blocks, so any chunking of the stream gives the same calibrations and outputs.
The Static tube (:func:`~rimless.detect.thesis.static_bounds`) follows the calibration in
force, at the forgotten mean speed of the moving samples.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np

from rimless._typing import BoolArray, FloatArray
from rimless.detect.calibration import (
    WheelCalibration,
    calibrated_currents_columns,
    fit_wheel,
)
from rimless.detect.modelterms import friction_terms, model_terms_columns
from rimless.detect.thesis import static_bounds
from rimless.params import Params

__all__ = ["MOVING_RAD_S", "CalibratedRows", "OnlineCalibrator"]

MOVING_RAD_S = 0.05
"""Wheel speed below which a sample carries no angle or friction information, rad/s (as
:func:`~rimless.detect.calibrate`)."""

_RIDGE = 1e-9  # relative ridge of the forgotten normal equations (keeps them invertible)


@dataclass(frozen=True, slots=True)
class CalibratedRows:
    """What :meth:`OnlineCalibrator.process` returns, shape (rows, motors) each.

    Attributes:
        free_a: calibrated I_f (the filtered current before the wheel is calibrated), A.
        contact_a: calibrated I_c (likewise), A.
        ready: whether the wheel was calibrated at the row.
        lower_a: the Static tube's lower bound b_l in force (NaN before calibration), A.
        upper_a: its upper bound b_u, A.
    """

    free_a: FloatArray
    contact_a: FloatArray
    ready: BoolArray
    lower_a: FloatArray
    upper_a: FloatArray


class OnlineCalibrator:
    """Warm-up and slowly adapting calibration of every wheel (module docstring).

    Args:
        params: the rover parameters.
        motor_ids: the motors, in column order.
        variant: model variant.
        warmup_samples, block_samples, half_life_samples: see the module docstring.
        static_half_width: the Static tube's half-width (``ThesisSettings``).
        wheels: a given calibration (angle references unknown): only the angle reference is
            fitted at the warm-up, nothing adapts. None: everything is fitted and adapts.
    """

    def __init__(
        self,
        params: Params,
        motor_ids: Sequence[str],
        *,
        variant: str,
        warmup_samples: int,
        block_samples: int,
        half_life_samples: int,
        static_half_width: float,
        wheels: Sequence[WheelCalibration] | None = None,
    ) -> None:
        if warmup_samples < 1 or block_samples < 1 or half_life_samples < 1:
            raise ValueError("warm-up, block and half-life must be at least one sample")
        self.params = params
        self.motor_ids = tuple(motor_ids)
        self.variant = variant
        self.warmup_samples = int(warmup_samples)
        self.block = int(block_samples)
        self.forget = 0.5 ** (block_samples / half_life_samples)
        self.half_width = static_half_width
        self.adapt = wheels is None
        m = len(self.motor_ids)
        self._given = None if wheels is None else tuple(wheels)
        self.wheels: list[WheelCalibration] = (
            [WheelCalibration() for _ in range(m)] if wheels is None else list(wheels)
        )
        self.refs = np.zeros(m)
        self.ready = np.zeros(m, dtype=bool)
        self._lower = np.full(m, math.nan)
        self._upper = np.full(m, math.nan)
        self._normal = np.zeros((m, 5, 5))
        self._rhs = np.zeros((m, 5))
        self._speed = np.zeros((m, 2))  # forgotten sum of |w| of moving samples, and count
        self._warm: list[list[FloatArray]] = [[] for _ in range(m)]
        self._pending: list[FloatArray] = []
        self._n_seen = 0

    def process(
        self,
        current: FloatArray,
        position: FloatArray,
        velocity: FloatArray,
        acceleration: FloatArray,
        enabled: BoolArray,
    ) -> CalibratedRows:
        """The next front-end rows in; the model and readiness under the calibration in force."""
        rows = current.shape[0]
        m = len(self.motor_ids)
        free = np.empty((rows, m))
        contact = np.empty((rows, m))
        ready = np.empty((rows, m), dtype=bool)
        lower = np.empty((rows, m))
        upper = np.empty((rows, m))
        a = 0
        while a < rows:
            b = min(rows, a + self.block - self._n_seen % self.block)
            sl = slice(a, b)
            f, c = self._model(position[sl], velocity[sl], acceleration[sl])
            cur = current[sl]
            free[sl] = np.where(self.ready, f, cur)
            contact[sl] = np.where(self.ready, c, cur)
            ready[sl] = self.ready
            lower[sl] = self._lower
            upper[sl] = self._upper
            moving = enabled[sl] & (np.abs(velocity[sl]) > MOVING_RAD_S)
            self._pending.append(
                np.stack([cur, position[sl], velocity[sl], acceleration[sl], moving], axis=-1)
            )
            self._n_seen += b - a
            a = b
            if self._n_seen % self.block == 0:
                self._update(np.concatenate(self._pending))
                self._pending = []
        return CalibratedRows(free, contact, ready, lower, upper)

    def _model(
        self, position: FloatArray, velocity: FloatArray, acceleration: FloatArray
    ) -> tuple[FloatArray, FloatArray]:
        return calibrated_currents_columns(
            self.params,
            self.motor_ids,
            self.wheels,
            angle_rad=position + self.refs,
            velocity_rad_s=velocity,
            acceleration_rad_s2=acceleration,
            variant=self.variant,
        )

    def _update(self, block: FloatArray) -> None:
        """One whole block of rows (rows, motors, 5: current, position, velocity, acc, moving)."""
        period = 2.0 * math.pi / self.params.geometry.spoke_count
        changed = False
        for j, mid in enumerate(self.motor_ids):
            rows = block[block[:, j, 4] != 0, j, :4]
            if not self.ready[j]:
                if rows.shape[0]:
                    self._warm[j].append(rows)
                warm = np.concatenate(self._warm[j]) if self._warm[j] else np.zeros((0, 4))
                # (unwrapped: an angle reported modulo a revolution jumps by 2 pi)
                turned = np.ptp(np.unwrap(warm[:, 1])) if warm.shape[0] else 0.0
                if warm.shape[0] >= self.warmup_samples and turned >= period:
                    self._start(j, mid, warm)
                    self._warm[j] = []
                    changed = True
            elif self.adapt and rows.shape[0]:
                self._adapt(j, mid, rows)
                changed = True
            if self.ready[j] and rows.shape[0]:
                self._speed[j] = self.forget * self._speed[j] + (
                    np.abs(rows[:, 2]).sum(),
                    rows.shape[0],
                )
        if changed or np.any(self.ready):
            self._tube()

    def _design(self, mid: str, rows: FloatArray, ref: float) -> tuple[FloatArray, FloatArray]:
        inertia, gravity = model_terms_columns(
            self.params,
            (mid,),
            angle_rad=(rows[:, 1] + ref)[:, None],
            velocity_rad_s=rows[:, 2:3],
            acceleration_rad_s2=rows[:, 3:4],
            variant=self.variant,
        )
        sgn, w = friction_terms(rows[:, 2])
        free = np.column_stack([np.ones_like(w), sgn, w, inertia[:, 0]])
        return free, gravity[:, 0]

    def _start(self, j: int, mid: str, warm: FloatArray) -> None:
        wheel, X = fit_wheel(
            self.params,
            mid,
            current_a=warm[:, 0],
            position_rad=warm[:, 1],
            velocity_rad_s=warm[:, 2],
            acceleration_rad_s2=warm[:, 3],
            variant=self.variant,
        )
        self.refs[j] = wheel.angle_reference_rad
        if self._given is not None:
            self.wheels[j] = replace(self._given[j], angle_reference_rad=wheel.angle_reference_rad)
        else:
            self.wheels[j] = wheel
            self._normal[j] = X.T @ X
            self._rhs[j] = X.T @ warm[:, 0]
        self._speed[j] = (np.abs(warm[:, 2]).sum(), warm.shape[0])
        self.ready[j] = True

    def _adapt(self, j: int, mid: str, rows: FloatArray) -> None:
        y = rows[:, 0]
        free, gravity = self._design(mid, rows, float(self.refs[j]))
        f_j, c_j = self._column(j, rows)
        z = np.abs(y - c_j) < np.abs(y - f_j)
        X = np.column_stack([free, gravity * z])
        self._normal[j] = self.forget * self._normal[j] + X.T @ X
        self._rhs[j] = self.forget * self._rhs[j] + X.T @ y
        d = np.sqrt(np.diag(self._normal[j]))
        d[d == 0] = 1.0
        a = self._normal[j] / np.outer(d, d) + _RIDGE * np.eye(5)
        beta = np.linalg.solve(a, self._rhs[j] / d) / d
        k_t = self.params.drive.torque_constant_nm_per_a
        iota = self.params.drive.gear_ratio
        old = self.wheels[j]
        gain = float(beta[4]) if beta[4] > 0 else old.gain
        self.wheels[j] = replace(
            old,
            gain=gain,
            offset_a=float(beta[0]),
            coulomb_friction_nm=float(beta[1]) * k_t / gain,
            viscous_friction_nm_s_per_rad=float(beta[2]) * k_t / (gain * iota),
        )

    def _column(self, j: int, rows: FloatArray) -> tuple[FloatArray, FloatArray]:
        f, c = calibrated_currents_columns(
            self.params,
            (self.motor_ids[j],),
            (self.wheels[j],),
            angle_rad=(rows[:, 1] + self.refs[j])[:, None],
            velocity_rad_s=rows[:, 2:3],
            acceleration_rad_s2=rows[:, 3:4],
            variant=self.variant,
        )
        return f[:, 0], c[:, 0]

    def _tube(self) -> None:
        speed = np.where(
            self._speed[:, 1] > 0, self._speed[:, 0] / np.maximum(self._speed[:, 1], 1e-300), 1.0
        )
        lo, hi = static_bounds(
            self.params,
            self.motor_ids,
            self.wheels,
            typical_velocity_rad_s=speed,
            variant=self.variant,
            half_width=self.half_width,
        )
        self._lower = np.where(self.ready, lo, math.nan)
        self._upper = np.where(self.ready, hi, math.nan)
