"""Cheap synthetic recordings for throughput and scaling runs (not the simulator).

A throughput or scaling figure needs many samples of the right shape, not physics: these
recordings are closed-form functions of the sample index, so any stretch of a long recording
can be made on its own (chunk by chunk) without holding the rest. Each motor drives at about
2 rad/s with a slow speed variation; its current is the model's expected contact current
(:func:`rimless.model.expected_currents`) while a synthetic "contact" pattern is on and the
free-wheel current while it is off, plus white noise. They are not a detection benchmark
(that is the simulator's suite): the pattern is arbitrary and the noise level made up.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from rimless.model import expected_currents
from rimless.params import Params, load_params
from rimless.recording import MotorTrace, Recording

__all__ = ["DEFAULT_MOTOR_IDS", "synthetic_recording"]

DEFAULT_MOTOR_IDS: tuple[str, ...] = ("01", "02", "03", "04", "05", "06")
"""The six SCOUT motors."""

_SPEED_RAD_S = 2.0  # mean wheel speed, rad/s (the thesis's drive speed, sect. 5.1)
_SPEED_SWING_RAD_S = 0.3  # amplitude of the slow speed variation, rad/s (made up)
_SPEED_PERIOD_S = 20.0  # its period, s (made up)
_NOISE_A = 0.05  # current noise, A standard deviation (made up; order of thesis fig. 5.4)


def synthetic_recording(
    *,
    n_samples: int,
    start_sample: int = 0,
    motor_ids: Sequence[str] = DEFAULT_MOTOR_IDS,
    sample_rate_hz: float = 100.0,
    current_gain: float = 1.0,
    seed: int = 0,
    params: Params | None = None,
) -> Recording:
    """Samples ``start_sample .. start_sample + n_samples - 1`` of a synthetic recording.

    Two calls with adjacent ranges give the two halves of the one call over both ranges (the
    noise is drawn per call from ``(seed, start_sample)``, so only it differs by chunking).

    Args:
        n_samples: time steps (>= 1).
        start_sample: index of the first time step (time 0 is sample 0).
        motor_ids: the motors; wheel loads come from ``params`` (the SCOUT loads for
            "01".."06"; other ids carry the mean load).
        sample_rate_hz: sample rate, Hz.
        current_gain: factor on every current (a sensor of another scale).
        seed: seed of the noise.
        params: the rover; default the embedded SCOUT set.

    Returns:
        a :class:`Recording` with ``ground_truth_contact`` set to the synthetic pattern.
    """
    if n_samples < 1:
        raise ValueError(f"n_samples must be >= 1, got {n_samples}")
    p = load_params() if params is None else params
    k = np.arange(start_sample, start_sample + n_samples, dtype=np.float64)
    t = k / sample_rate_hz
    loads = p.rover.wheel_load_kg
    mean_load = float(np.mean(list(loads.values())))
    rng = np.random.default_rng([seed, start_sample])
    motors: dict[str, MotorTrace] = {}
    truth: dict[str, np.ndarray] = {}
    omega = 2.0 * np.pi / _SPEED_PERIOD_S
    for index, motor_id in enumerate(motor_ids):
        theta = 0.7 * index
        arg = omega * t + theta
        velocity = _SPEED_RAD_S + _SPEED_SWING_RAD_S * np.sin(arg)
        position = _SPEED_RAD_S * t - _SPEED_SWING_RAD_S / omega * (np.cos(arg) - np.cos(theta))
        acceleration = _SPEED_SWING_RAD_S * omega * np.cos(arg)
        period_s = 6.0 + index
        contact = (np.sin(2.0 * np.pi * t / period_s + theta) > -0.2).astype(np.uint8)
        model = expected_currents(
            p,
            angle_rad=position,
            velocity_rad_s=velocity,
            acceleration_rad_s2=acceleration,
            wheel_load_kg=loads.get(motor_id, mean_load),
        )
        current = np.where(contact == 1, model.contact_a, model.free_a)
        current = current_gain * (current + _NOISE_A * rng.standard_normal(n_samples))
        motors[motor_id] = MotorTrace(
            current_a=np.asarray(current, dtype=np.float64),
            position_rad=np.asarray(position, dtype=np.float64),
            velocity_rad_s=np.asarray(velocity, dtype=np.float64),
            enabled=np.ones(n_samples, dtype=bool),
        )
        truth[motor_id] = contact
    return Recording(
        time_s=t,
        sample_rate_hz=sample_rate_hz,
        motors=motors,
        ground_truth_contact=truth,
        attrs={"generator": "rimless.bench.synthetic", "seed": seed},
        source=f"<synthetic samples {start_sample}..{start_sample + n_samples - 1}>",
    )
