"""``simulate()``: one case, one seed, one :class:`rimless.recording.Recording`."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

import numpy as np

from rimless.errors import ParameterError
from rimless.params import Params, load_params
from rimless.recording import AttrValue, MotorTrace, Recording
from rimless.sim._mujoco import import_mujoco
from rimless.sim.cases import build_case
from rimless.sim.config import Compliance, ContactTruth, DriveTuning, Integration
from rimless.sim.engine import contact_with_hysteresis, run_scene
from rimless.sim.sensor import SensorModel, measure

__all__ = ["MAX_SLOPE_RAD", "FrameCallback", "scale_loads", "simulate"]

FrameCallback = Callable[[object, object, float], None]

MAX_SLOPE_RAD = 0.5
"""The steepest ground :func:`simulate` builds, rad (about 29 degrees, either way): a choice,
well within the feet's grip (:attr:`rimless.sim.config.Compliance.foot_friction` = 1 holds up to
45 degrees)."""


def scale_loads(params: Params, load_scale: float) -> Params:
    """The parameter set with every wheel load (and the rover mass) scaled."""
    if not (math.isfinite(load_scale) and load_scale > 0):
        raise ParameterError(f"load_scale: must be a positive number, got {load_scale!r}")
    if load_scale == 1.0:
        return params
    rover = dataclasses.replace(
        params.rover,
        total_mass_kg=params.rover.total_mass_kg * load_scale,
        wheel_load_kg={k: v * load_scale for k, v in params.rover.wheel_load_kg.items()},
    )
    return dataclasses.replace(params, rover=rover)


def simulate(
    case: str,
    *,
    gait: str | None = None,
    commands: str | None = None,
    speed_rad_s: float = 2.0,
    duration_s: float = 10.0,
    terrain: str | int | None = None,
    slope_rad: float = 0.0,
    seed: int = 0,
    current_gain: float = 1.0,
    params: Params | None = None,
    sensor: SensorModel | None = None,
    load_scale: float = 1.0,
    compliance: Compliance | None = None,
    tuning: DriveTuning | None = None,
    integration: Integration | None = None,
    truth: ContactTruth | None = None,
    frame_callback: FrameCallback | None = None,
) -> Recording:
    """Simulate one case (see :data:`rimless.sim.CASES`) and return what a controller logs.

    Args:
        case: the case name.
        gait: ``"sync"`` or ``"tripod"`` (rover cases; default per case).
        commands: ``"constant"`` (the speed ``speed_rad_s``) or ``"operator"`` (random
            commands: speed changes, stops, reversing, turns; :data:`rimless.sim.cases.COMMANDS`);
            default ``"operator"`` for ``rover-rough``, else ``"constant"``.
        speed_rad_s: commanded wheel velocity, rad/s (the random commands' scale).
        duration_s: recording length, s.
        terrain: ``"flat"``, ``"rough"`` (heightfield from ``seed``) or an integer terrain
            seed; default per case.
        slope_rad: the ground's inclination in the direction a positive wheel velocity drives,
            rad (positive: uphill), at most ``MAX_SLOPE_RAD`` either way; the whole scene is
            tilted (gravity, :class:`rimless.sim.mjcf.SceneSpec`).
        seed: the random seed: start angles, random commands, sensor figures and noise.
        current_gain: the reported current's scale (1: amperes of winding current).
        params: the rover parameters (default SCOUT).
        sensor: the sensor model; default :meth:`SensorModel.randomised` from ``seed``. Pass
            :meth:`SensorModel.ideal` to switch every artefact off.
        load_scale: factor on every wheel load.
        compliance, tuning, integration, truth: simulation figures (defaults documented in
            :mod:`rimless.sim.config`).
        frame_callback: called as ``f(model, data, time_s)`` after every sample (video).

    Deterministic for given arguments.
    """
    if not (math.isfinite(slope_rad) and abs(slope_rad) <= MAX_SLOPE_RAD):
        raise ParameterError(
            f"slope_rad: must be a finite angle within +-{MAX_SLOPE_RAD} rad, got {slope_rad!r}"
        )
    if not (math.isfinite(current_gain) and current_gain > 0):
        raise ParameterError(f"current_gain: must be a positive number, got {current_gain!r}")
    mujoco = import_mujoco()
    base = load_params() if params is None else params
    p = scale_loads(base, load_scale)
    compliance = compliance or Compliance()
    tuning = tuning or DriveTuning()
    integration = integration or Integration()
    truth = truth or ContactTruth()
    seq = np.random.SeedSequence([int(seed), 0x5C0A7])
    case_rng, sensor_rng, noise_rng = (np.random.default_rng(s) for s in seq.spawn(3))
    setup = build_case(
        case,
        params=p,
        gait=gait,
        speed_rad_s=float(speed_rad_s),
        duration_s=float(duration_s),
        terrain=terrain,
        seed=int(seed),
        dt=integration.control_period_s,
        compliance=compliance,
        rng=case_rng,
        commands=commands,
    )
    sensor = sensor or SensorModel.randomised(sensor_rng)
    true = run_scene(
        p,
        dataclasses.replace(setup.spec, slope_rad=float(slope_rad)),
        setup.schedule,
        initial_angle_rad=setup.initial_angle_rad,
        compliance=compliance,
        tuning=tuning,
        integration=integration,
        settle_s=setup.settle_s,
        frame_callback=frame_callback,
    )
    contact = contact_with_hysteresis(
        true.foot_load_n,
        on_n=truth.on_fraction * true.static_load_n,
        off_n=truth.off_fraction * true.static_load_n,
    )
    meas = measure(
        time_s=true.time_s,
        current_a=true.current_a,
        angle_rad=true.angle_rad,
        velocity_rad_s=true.velocity_rad_s,
        enabled=true.enabled,
        gear_ratio=p.drive.gear_ratio,
        sensor=sensor,
        current_gain=float(current_gain),
        rng=noise_rng,
    )
    keep = meas.keep
    ids = setup.spec.wheel_ids
    motors: dict[str, MotorTrace] = {}
    gt: dict[str, np.ndarray] = {}
    attrs: dict[str, AttrValue] = {
        "source": "rimless.sim",
        "simulator": f"mujoco {mujoco.__version__}",
        "case": case,
        "gait": setup.gait,
        "speed_rad_s": float(speed_rad_s),
        "duration_s": float(duration_s),
        "terrain": setup.terrain,
        "slope_rad": float(slope_rad),
        "seed": int(seed),
        "current_gain": float(current_gain),
        "load_scale": float(load_scale),
        "params_source": p.source,
        "spoke_count": p.geometry.spoke_count,
        "timestep_s": integration.timestep_s,
        "spoke_static_deflection_m": compliance.spoke_static_deflection_m,
        "spoke_damping_ratio": compliance.spoke_damping_ratio,
        "foot_timeconst_s": compliance.foot_timeconst_s,
        "contact_on_fraction": truth.on_fraction,
        "contact_off_fraction": truth.off_fraction,
        # the truth's foot load (TrueSignals.foot_load_n): recordings simulated before
        # 2026-12-14 took the force of each sample's last physics step and lack this key
        "contact_load": "mean over the sample's physics steps",
        "samples_dropped": int(true.time_s.shape[0] - keep.shape[0]),
    }
    attrs.update(setup.attrs)
    attrs.update(sensor.to_attrs())
    for j, w in enumerate(ids):
        motors[w] = MotorTrace(
            current_a=meas.current_a[:, j],
            position_rad=meas.position_rad[:, j],
            velocity_rad_s=meas.velocity_rad_s[:, j],
            enabled=np.asarray(true.enabled[keep, j], dtype=bool),
            velocity_command_rad_s=np.asarray(true.velocity_command_rad_s[keep, j]),
        )
        gt[w] = np.asarray(contact[keep, j], dtype=np.uint8)
        attrs[f"ground_truth_angle_reference_rad_{w}"] = float(meas.angle_reference_rad[j])
        attrs[f"ground_truth_current_gain_{w}"] = float(meas.gain[j])
        attrs[f"ground_truth_current_offset_a_{w}"] = float(meas.offset_a[j])
        tripped = np.flatnonzero(true.tripped[:, j])
        attrs[f"tripped_{w}"] = bool(tripped.size)
        if tripped.size:
            attrs[f"trip_time_s_{w}"] = float(true.time_s[tripped[0]] - true.time_s[0])
    return Recording(
        time_s=meas.time_s,
        sample_rate_hz=1.0 / integration.control_period_s,
        motors=motors,
        ground_truth_contact=gt,
        attrs=attrs,
        source=f"<rimless.sim {case} seed={seed}>",
    )
