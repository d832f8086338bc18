"""The thesis's model-validation program (sect. 4.1.1; results fig. 5.1-5.3), for either model.

Two motions are integrated from initial conditions (``scipy.integrate.cumulative_trapezoid``):

- constant wheel speed, 2 rad/s (fig. 5.1a), starting at a touchdown (the standing spoke at
  ``psi = -pi/n``, where the gravity torque is largest, as the thesis describes fig. 5.1a);
- a sine acceleration of frequency 1 Hz and amplitude 1 rad/s^2 (fig. 5.1b), starting from
  the same angle at the same 2 rad/s so the wheel passes several spokes.

The model gives the free-wheel and contact torques and currents along both (fig. 5.1, 5.2a).
Then the semi-random motor current of sect. 4.1.1 (fig. 5.2b): in consecutive windows of
0.5 s plus a random 0-0.5 s, either I_f or I_c (picked at random) times a random factor in
[0, 1]; and both thesis detectors, Static (eq. 4.2) and Calculated (eq. 3.32-3.33), are run
on it through :func:`rimless.detect.detect` with an identity calibration (gain 1, offset 0,
angle reference 0: the signal is in the model's own scale), fig. 5.3. As the thesis says, the
semi-random signal has no right answer: this shows the detectors work as designed.

The thesis's time horizon is t = 5.0 s (sect. 4.1.1).
"""

from __future__ import annotations

import math

import numpy as np

from rimless._typing import FloatArray
from rimless.model import ExpectedCurrents
from rimless.params import Params, load_params
from rimless.recording import MotorTrace, Recording
from rimless.report.views import ModelValidationView

__all__ = [
    "CONSTANT_SPEED_RAD_S",
    "SINE_AMPLITUDE_RAD_S2",
    "SINE_FREQUENCY_HZ",
    "model_validation",
    "semi_random_current",
]

CONSTANT_SPEED_RAD_S = 2.0
"""The constant wheel speed of fig. 5.1a, rad/s (thesis sect. 5.1)."""
SINE_FREQUENCY_HZ = 1.0
"""Frequency of the example acceleration, Hz ("a sine function of frequency and amplitude
one", sect. 4.1.1)."""
SINE_AMPLITUDE_RAD_S2 = 1.0
"""Amplitude of the example acceleration, rad/s^2 (sect. 4.1.1)."""
HOLD_MIN_S = 0.5
"""Shortest hold of the semi-random current, t_min, s (sect. 4.1.1)."""
HOLD_RANDOM_S = 0.5
"""Largest random extension of a hold, t_rand in [0, 0.5] s (sect. 4.1.1)."""


def _integrate(rate: FloatArray, t: FloatArray, initial: float) -> FloatArray:
    from scipy.integrate import cumulative_trapezoid

    return np.asarray(initial + cumulative_trapezoid(rate, t, initial=0.0), dtype=np.float64)


def semi_random_current(
    time_s: FloatArray,
    free_a: FloatArray,
    contact_a: FloatArray,
    *,
    rng: np.random.Generator,
) -> tuple[FloatArray, FloatArray]:
    """The semi-random motor current of sect. 4.1.1 and which source each sample came from.

    Windows of ``0.5 + U[0, 0.5]`` s; in each, I_f or I_c (equally likely) times ``U[0, 1]``.

    Returns:
        ``(current_a, from_contact)``: the current, and 1.0 where it follows I_c, else 0.0.
    """
    t = np.asarray(time_s, dtype=np.float64)
    out = np.empty_like(t)
    src = np.empty_like(t)
    start = 0
    while start < t.size:
        hold = HOLD_MIN_S + rng.uniform(0.0, HOLD_RANDOM_S)
        stop = int(np.searchsorted(t, t[start] + hold, side="left"))
        stop = max(stop, start + 1)
        use_contact = bool(rng.integers(0, 2))
        factor = rng.uniform(0.0, 1.0)
        base = contact_a if use_contact else free_a
        out[start:stop] = factor * base[start:stop]
        src[start:stop] = 1.0 if use_contact else 0.0
        start = stop
    return out, src


def model_validation(
    params: Params | None = None,
    *,
    variant: str = "physical",
    duration_s: float = 5.0,
    sample_rate_hz: float = 100.0,
    wheel_id: str | None = None,
    seed: int = 0,
) -> ModelValidationView:
    """Run the validation program; returns the arrays of fig. 5.1-5.3 as a report view."""
    from rimless.detect import Calibration, WheelCalibration, detect
    from rimless.model import check_variant, expected_currents

    check_variant(variant)
    p = load_params(None) if params is None else params
    wheel = wheel_id or sorted(p.rover.wheel_load_kg)[0]
    load_kg = float(p.rover.wheel_load_kg[wheel])
    n = p.geometry.spoke_count
    dt = 1.0 / sample_rate_hz
    t: FloatArray = np.asarray(np.arange(round(duration_s * sample_rate_hz)) * dt, dtype=np.float64)
    phi0 = math.pi - math.pi / n  # a touchdown: psi = -pi/n

    def model(phi: FloatArray, w: FloatArray, a: FloatArray) -> ExpectedCurrents:
        return expected_currents(
            p,
            angle_rad=phi,
            velocity_rad_s=w,
            acceleration_rad_s2=a,
            wheel_load_kg=np.full(phi.shape, load_kg),
            variant=variant,
        )

    # constant speed (fig. 5.1a)
    a_c = np.zeros_like(t)
    w_c = _integrate(a_c, t, CONSTANT_SPEED_RAD_S)
    phi_c = _integrate(w_c, t, phi0)
    ec = model(phi_c, w_c, a_c)
    # sine acceleration (fig. 5.1b, 5.2a)
    a_s = SINE_AMPLITUDE_RAD_S2 * np.sin(2.0 * math.pi * SINE_FREQUENCY_HZ * t)
    w_s = _integrate(a_s, t, CONSTANT_SPEED_RAD_S)
    phi_s = _integrate(w_s, t, phi0)
    es = model(phi_s, w_s, a_s)
    # semi-random current along the constant-speed run (fig. 5.2b), thesis detectors (5.3)
    rng = np.random.default_rng(seed)
    current, _ = semi_random_current(t, ec.free_a, ec.contact_a, rng=rng)
    source = f"model-validation ({variant})"
    rec = Recording(
        time_s=t,
        sample_rate_hz=sample_rate_hz,
        motors={wheel: MotorTrace(current_a=current, position_rad=phi_c, velocity_rad_s=w_c)},
        source=source,
    )
    cal = Calibration(
        wheels={wheel: WheelCalibration()},
        variant=variant,
        spoke_count=n,
        angle_references={source: {wheel: 0.0}},
    )
    detections: dict[str, FloatArray] = {}
    tube: tuple[float, float] | None = None
    for method in ("static", "calculated"):
        res = detect(rec, method=method, params=p, calibration=cal, variant=variant)
        detections[method] = np.asarray(res.contact[wheel], dtype=np.float64)
        lower, upper = res.traces[wheel].static_lower_a, res.traces[wheel].static_upper_a
        if lower is not None and upper is not None:
            # offline the tube is one pair of bounds per wheel (fig. 3.7, 5.3)
            tube = (float(np.nanmedian(lower)), float(np.nanmedian(upper)))
    return ModelValidationView(
        variant=variant,
        constant_time_s=t,
        constant_velocity_rad_s=w_c,
        constant_gravity_torque_nm=ec.gravity_torque_nm,
        constant_free_torque_nm=ec.free_motor_torque_nm,
        constant_contact_torque_nm=ec.contact_motor_torque_nm,
        constant_free_current_a=ec.free_a,
        constant_contact_current_a=ec.contact_a,
        sine_time_s=t,
        sine_angle_rad=phi_s,
        sine_velocity_rad_s=w_s,
        sine_acceleration_rad_s2=a_s,
        sine_free_torque_nm=es.free_motor_torque_nm,
        sine_contact_torque_nm=es.contact_motor_torque_nm,
        sine_free_current_a=es.free_a,
        sine_contact_current_a=es.contact_a,
        random_time_s=t,
        random_current_a=current,
        random_free_current_a=ec.free_a,
        random_contact_current_a=ec.contact_a,
        random_detections=detections,
        static_bounds_a=tube,
    )
