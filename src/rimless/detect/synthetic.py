"""Synthetic recordings from the model with randomised physics, for validating detectors.

Independent of the simulator: each wheel turns at a randomised speed profile, its contact
follows a gait (``"sync"``: always on the ground; ``"tripod"``: on the ground while its
standing foot is within a randomised angle of the vertical; ``"free"``: never), and the
current is ``offset + gain (I_inertia + z I_gravity + friction) + noise``, low-passed by the
current loop, with every quantity randomised per wheel: load (0.5-1.5 x the parameter set's),
friction, gain, offset, noise (Gaussian, 2-20 % of the peak gravity current, plus a slow
drift), angle reference, speed.
"""

from __future__ import annotations

import math

import numpy as np

from rimless.detect.modelterms import spoke_deviation_rad, wheel_load_kg
from rimless.model import expected_currents
from rimless.params import Params, load_params
from rimless.recording import MotorTrace, Recording

__all__ = ["GAITS", "synthetic_recording"]

GAITS = ("sync", "tripod", "free")


def synthetic_recording(
    *,
    gait: str = "sync",
    duration_s: float = 10.0,
    seed: int = 0,
    gain: float | None = None,
    speed_rad_s: float | None = None,
    params: Params | None = None,
    sample_rate_hz: float = 100.0,
    noise_fraction: float | None = None,
) -> Recording:
    """A recording of six wheels (ids of the parameter set) with ``ground_truth_contact``."""
    if gait not in GAITS:
        raise ValueError(f"gait must be one of {GAITS}, got {gait!r}")
    params = load_params(None) if params is None else params
    rng = np.random.default_rng(seed)
    n = params.geometry.spoke_count
    dt = 1.0 / sample_rate_hz
    count = round(duration_s * sample_rate_hz)
    t = np.arange(count, dtype=np.float64) * dt
    ids = sorted(params.rover.wheel_load_kg) or [f"{i:02d}" for i in range(1, 7)]
    g = float(rng.choice([0.1, 1.0])) if gain is None else gain
    speed = float(rng.uniform(0.5, 5.0)) if speed_rad_s is None else speed_rad_s
    motors: dict[str, MotorTrace] = {}
    truth: dict[str, np.ndarray] = {}
    k_t = params.drive.torque_constant_nm_per_a
    for mid in ids:
        ramp = np.clip(t / rng.uniform(0.3, 1.5), 0.0, 1.0)
        wobble = 1.0 + 0.15 * np.sin(2 * math.pi * rng.uniform(0.05, 0.3) * t + rng.uniform(0, 6))
        w_cmd = speed * ramp * wobble
        phi0 = rng.uniform(0, 2 * math.pi)
        phi = phi0 + np.cumsum(w_cmd) * dt
        psi = spoke_deviation_rad(phi, n)
        if gait == "sync":
            z = np.ones(count, dtype=np.uint8)
        elif gait == "free":
            z = np.zeros(count, dtype=np.uint8)
        else:
            half = rng.uniform(0.4, 0.9) * math.pi / n
            z = (np.abs(psi) < half).astype(np.uint8)
        load = wheel_load_kg(params, mid) * rng.uniform(0.5, 1.5)
        # the speed controller sags a little while lifting the load
        vel = w_cmd * (1.0 - 0.05 * z * (-np.sin(psi)) / math.sin(math.pi / n))
        acc = np.gradient(vel, dt)
        ec = expected_currents(
            params,
            angle_rad=phi,
            velocity_rad_s=vel,
            acceleration_rad_s2=acc,
            wheel_load_kg=load,
            coulomb_friction_nm=params.drive.coulomb_friction_nm * rng.uniform(0.5, 2.0),
            viscous_friction_nm_s_per_rad=rng.uniform(0.0, 2e-5),
        )
        ideal = np.where(z == 1, ec.contact_a, ec.free_a)
        peak = load * params.rover.gravity_m_s2 * params.geometry.leg_length_m
        peak *= math.sin(math.pi / n) / (params.drive.gear_ratio * k_t)
        frac = rng.uniform(0.02, 0.2) if noise_fraction is None else noise_fraction
        noise = rng.normal(0.0, frac * peak, count)
        drift = 0.05 * peak * np.sin(2 * math.pi * rng.uniform(0.01, 0.05) * t)
        lp = np.empty(count)
        acc_lp = ideal[0]
        beta = dt / (dt + rng.uniform(0.002, 0.01))
        for i in range(count):  # current-loop lag
            acc_lp += beta * (ideal[i] - acc_lp)
            lp[i] = acc_lp
        offset = rng.uniform(-0.2, 0.2) * peak
        current = offset + g * (lp + noise + drift)
        ref = rng.uniform(0, 2 * math.pi)
        motors[mid] = MotorTrace(
            current_a=current,
            position_rad=phi - ref,
            velocity_rad_s=vel + rng.normal(0.0, 0.01 * speed, count),
            enabled=np.ones(count, dtype=bool),
        )
        truth[mid] = z
    return Recording(
        time_s=t,
        sample_rate_hz=sample_rate_hz,
        motors=motors,
        ground_truth_contact=truth,
        attrs={"gait": gait, "seed": seed, "gain": g, "speed_rad_s": speed},
        source=f"<synthetic {gait} seed={seed}>",
    )
