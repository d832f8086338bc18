"""Running a scene: MuJoCo physics between 100 Hz control steps of the six (or one) drives.

Between two control steps MuJoCo integrates ``substeps`` physics steps, one call each (the
foot-load sensors are read at every one of them and averaged over the period). The fast parts
of the drive live in MuJoCo: the position reference is the integral of the velocity command
(an integrator actuator), position and velocity feedback are its affine bias (velocity
feedback implicit, so stable at any gain), and the hinge's actuator force range is the current
limit. The control step (vectorised numpy over all drives) does the
rest: the acceleration-limited velocity profile, the integral action, enable and disable, the
current limit in the direction of power flow, the winding current averaged over the period,
and the stuck-motor (over-current) protection.

Winding current (the model's physical variant, ``rimless.model.expected_currents``): with the
torque ``tau`` the drive puts on the hinge (armature included), the gearbox carries
``tau - N^2 J_r alpha`` to the wheel, so

``k_t I = g(tau - N^2 J_r alpha) + N J_r alpha + tau_c s + b N omega``,
``g(x) = x / (N eta)`` when the motor drives the wheel, ``x eta / N`` when the wheel drives the
motor (ERRATA 6), blended by ``s = tanh(omega / omega_s)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from rimless._typing import BoolArray, FloatArray
from rimless.model import DEFAULT_VELOCITY_SCALE_RAD_S, wheel_inertia
from rimless.params import Params
from rimless.sim._mujoco import import_mujoco
from rimless.sim.config import Compliance, DriveTuning, Integration
from rimless.sim.mjcf import SceneSpec, build_mjcf

__all__ = ["Schedule", "TrueSignals", "build_model", "contact_with_hysteresis", "run_scene"]


@dataclass(frozen=True, slots=True)
class Schedule:
    """What the operator commands, one row per control period.

    Attributes:
        velocity_target_rad_s: (samples, wheels) wheel velocity the operator asks for, rad/s
            (the drive's profile limits its acceleration).
        enable: (samples,) whether the drives are commanded on.
    """

    velocity_target_rad_s: FloatArray
    enable: BoolArray


@dataclass(frozen=True, slots=True)
class TrueSignals:
    """What actually happened, one row per control period (the end of each period).

    Attributes:
        time_s: time since the start of the recording, s.
        current_a: winding current averaged over the period, A.
        angle_rad: true wheel angle ``phi`` (model convention) at the sample, rad.
        velocity_rad_s: wheel velocity at the sample, rad/s.
        velocity_command_rad_s: the drive's profiled velocity command, rad/s.
        enabled: the drive is powered (commanded on and not tripped).
        tripped: the over-current protection has switched the drive off.
        foot_load_n: (samples, wheels) largest contact force on any foot of the wheel, N,
            averaged over the period's physics steps (the contact's impulse over the period
            per second, as ``current_a`` is the period's mean current). An instantaneous
            reading at the period's end sampled the contact's chatter from one physics step to
            the next: on a synchronous gait at 5 rad/s, 242 one-sample "air" gaps inside the
            stances of 10 s against 74 real air phases; averaged, 6.
        static_load_n: (wheels,) the static wheel weight the contact threshold refers to, N.
    """

    time_s: FloatArray
    current_a: FloatArray
    angle_rad: FloatArray
    velocity_rad_s: FloatArray
    velocity_command_rad_s: FloatArray
    enabled: BoolArray
    tripped: BoolArray
    foot_load_n: FloatArray
    static_load_n: FloatArray


def build_model(
    params: Params, spec: SceneSpec, *, compliance: Compliance, integration: Integration
) -> Any:
    """Compile the scene into an ``mujoco.MjModel`` (the heightfield's data filled in)."""
    mujoco = import_mujoco()
    xml = build_mjcf(params, spec, compliance=compliance, timestep_s=integration.timestep_s)
    model = mujoco.MjModel.from_xml_string(xml)
    if spec.terrain is not None:
        h = spec.terrain.heights_m
        lo = float(h.min())
        span = max(float(h.max()) - lo, 1e-4)
        model.hfield_data[:] = ((h - lo) / span).ravel()
    return model


def contact_with_hysteresis(
    load_n: FloatArray, *, on_n: FloatArray, off_n: FloatArray
) -> FloatArray:
    """0/1 contact from a load series: on above ``on_n``, off below ``off_n``, else unchanged.

    ``load_n`` is (samples, wheels); thresholds are per wheel. Starts out of contact.
    """
    state = np.where(load_n > on_n, 1.0, np.where(load_n < off_n, 0.0, np.nan))
    n = state.shape[0]
    idx = np.where(np.isnan(state), -1, np.arange(n)[:, None])
    last = np.maximum.accumulate(idx, axis=0)
    filled = np.take_along_axis(np.nan_to_num(state, nan=0.0), np.maximum(last, 0), axis=0)
    return np.where(last >= 0, filled, 0.0)


def run_scene(
    params: Params,
    spec: SceneSpec,
    schedule: Schedule,
    *,
    initial_angle_rad: FloatArray,
    compliance: Compliance,
    tuning: DriveTuning,
    integration: Integration,
    settle_s: float = 0.5,
    frame_callback: object = None,
) -> TrueSignals:
    """Simulate the schedule; ``frame_callback(model, data, time_s)`` sees every sample."""
    mujoco = import_mujoco()
    model = build_model(params, spec, compliance=compliance, integration=integration)
    data = mujoco.MjData(model)
    ids = spec.wheel_ids
    nw = len(ids)
    n_feet = params.geometry.spoke_count

    def jid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))

    def aid(name: str) -> int:
        return int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, name))

    hinges = np.array([jid(f"hinge_{w}") for w in ids])
    qadr = model.jnt_qposadr[hinges].copy()
    dadr = model.jnt_dofadr[hinges].copy()
    a_pos = np.array([aid(f"pos_{w}") for w in ids])
    a_ff = np.array([aid(f"ff_{w}") for w in ids])
    act_adr = model.actuator_actadr[a_pos].copy()
    sensor_adr = np.array(
        [
            model.sensor_adr[
                int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, f"load_{w}_{k}"))
            ]
            for w in ids
            for k in range(n_feet)
        ]
    )
    sensor_idx = (sensor_adr[:, None] + np.arange(3)[None, :]).ravel()
    # the MJCF declares the actuators per kind and only the load sensors (mjcf.build_mjcf):
    # the control step reads and writes them as contiguous slices, no gathers
    run = np.arange(nw)
    if not (
        np.array_equal(a_pos, a_pos[0] + run)
        and np.array_equal(a_ff, a_ff[0] + run)
        and np.array_equal(act_adr, act_adr[0] + run)
        and np.array_equal(sensor_idx, np.arange(model.nsensordata))
    ):
        raise RuntimeError("rimless.sim: MJCF actuator/sensor layout is not the one expected")

    # drive chain figures
    d = params.drive
    N = d.gear_ratio
    eta = d.gearbox_efficiency
    k_t = d.torque_constant_nm_per_a
    j_r = d.motor_inertia_kg_m2 + d.gearbox_inertia_kg_m2
    armature = N**2 * j_r
    tau_c = d.coulomb_friction_nm
    visc = d.viscous_friction_nm_s_per_rad
    mean_f = (1.0 / eta + eta) / 2.0
    half_f = (1.0 / eta - eta) / 2.0
    w_s = DEFAULT_VELOCITY_SCALE_RAD_S
    j_nom = armature + wheel_inertia(params.geometry, params.masses).wheel_inertia_kg_m2
    kv = j_nom * 2.0 * math.pi * tuning.velocity_bandwidth_hz
    kp = kv * 2.0 * math.pi * tuning.position_bandwidth_hz
    ki = kp / tuning.integral_time_s
    k_hold = tuning.hold_stiffness_nm_per_rad
    d_hold = 2.0 * 0.7 * math.sqrt(k_hold * j_nom)
    big = 1e4
    dt = integration.control_period_s
    nsub = integration.substeps
    a_max = tuning.acceleration_limit_rad_s2 * dt
    n_trip = max(1, round(tuning.trip_delay_s / dt))
    stuck_speed = tuning.stuck_speed_rad_s

    # initial state: wheels at their angles, drives off (gearbox holding)
    data.qpos[qadr] = initial_angle_rad
    mujoco.mj_forward(model, data)
    data.act[act_adr] = data.qpos[qadr]

    gain = model.actuator_gainprm
    bias = model.actuator_biasprm
    frc = model.jnt_actfrcrange
    free_range = np.array([-big, big])

    def set_mode(on: BoolArray) -> None:
        gain[a_pos, 0] = np.where(on, kp, k_hold)
        bias[a_pos, 1] = -gain[a_pos, 0]
        bias[a_pos, 2] = np.where(on, -kv, -d_hold)

    # the load sensors (they do not act on the physics) are off while the rover settles, and
    # read at every physics step of the recording: a sample's foot load is their mean over the
    # period (TrueSignals.foot_load_n)
    opt = model.opt
    flags_on = int(opt.disableflags)
    flags_off = flags_on | int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    step = mujoco.mj_step

    off = np.zeros(nw, dtype=bool)
    set_mode(off)
    frc[hinges] = free_range
    data.ctrl[:] = 0.0
    opt.disableflags = flags_off
    for _ in range(max(0, round(settle_s / dt))):
        step(model, data, nstep=nsub)
    opt.disableflags = flags_on
    data.act[act_adr] = data.qpos[qadr]

    n = schedule.enable.shape[0]
    out_q = np.zeros((n + 1, nw))
    out_w = np.zeros((n + 1, nw))
    out_act = np.zeros((n + 1, nw))
    out_ff = np.zeros((n, nw))
    out_range = np.zeros((n, 2 * nw))  # [:, :nw] lower, [:, nw:] upper torque limit
    out_cmd = np.zeros((n, nw))
    out_en = np.zeros((n, nw), dtype=bool)
    out_trip = np.zeros((n, nw), dtype=bool)
    out_load_raw = np.zeros((n, model.nsensordata))

    u_int = np.zeros(nw)
    tripped = np.zeros(nw, dtype=bool)
    over = np.zeros(nw, dtype=np.int64)
    enabled = off.copy()
    all_on = False
    any_on = False
    over_any = False
    en_f = np.zeros(nw)  # enabled as 0.0 / 1.0
    targets = schedule.velocity_target_rad_s
    enable_cmd = schedule.enable.tolist()
    en_prev: object = None
    trip_new = False
    i_lim = d.current_limit_a
    i_trip = d.overcurrent_trip_a
    # |I| <= |tau| / (eta N k_t) for any s: below this torque no drive can be over the limit
    tau_safe = 0.999 * i_trip * N * k_t / (mean_f + half_f)
    v_over_r = d.supply_voltage_v / d.terminal_resistance_ohm
    kw_over_r = k_t * N / d.terminal_resistance_ohm
    t0 = data.time
    qpos = data.qpos
    qvel = data.qvel
    act = data.act[act_adr[0] : act_adr[0] + nw]
    # the velocity command is the position actuator's control itself (MuJoCo never writes it)
    w_cmd = data.ctrl[a_pos[0] : a_pos[0] + nw]
    ff = data.ctrl[a_ff[0] : a_ff[0] + nw]
    qfrc = data.qfrc_actuator
    sens = data.sensordata
    out_q[0] = qpos[qadr]
    out_w[0] = qvel[dadr]
    out_act[0] = act
    # the hinges' actuator force ranges, as one flat index: [lower limits, upper limits]
    frc_flat = frc.reshape(-1)
    if not np.shares_memory(frc_flat, frc):
        raise RuntimeError("rimless.sim: jnt_actfrcrange is not contiguous")
    frc_idx = np.concatenate([2 * hinges, 2 * hinges + 1])
    free_flat = np.concatenate([np.full(nw, -big), np.full(nw, big)])
    lim = np.zeros(2 * nw)  # [lower, upper] torque limit at the wheel, N m
    lo = lim[:nw]
    hi = lim[nw:]
    s = np.zeros(nw)
    tmp = np.zeros(nw)
    den = np.zeros(nw)

    # constants as arrays: numpy's ufuncs take same-shape operands fastest (no broadcasting,
    # no Python float conversion per call)
    def full(value: float, size: int = nw) -> FloatArray:
        return np.full(size, value)

    c_amax, c_mamax, c_iws = full(a_max), full(-a_max), full(1.0 / w_s)
    c_kw, c_vr, c_ilim, c_milim = full(-kw_over_r), full(v_over_r), full(i_lim), full(-i_lim)
    c_tauc, c_visc, c_n = full(tau_c), full(visc * N), full(N)
    c_half, c_mean, c_floor, c_mfloor = full(half_f), full(mean_f), full(0.05), full(-0.05)
    c_kidt, c_kv, c_nkt2 = full(ki * dt), full(kv), full(N * k_t, 2 * nw)
    subtract, add, multiply, divide = np.subtract, np.add, np.multiply, np.divide
    minimum, maximum = np.minimum, np.maximum
    for k in range(n):
        q0 = out_q[k]
        w0 = out_w[k]
        act0 = out_act[k]
        en_k = enable_cmd[k]
        if en_k != en_prev or trip_new:
            en_prev = en_k
            trip_new = False
            now = ~tripped if en_k else np.zeros(nw, dtype=bool)
            changed = now != enabled
            if changed.any():
                set_mode(now)
                act[:] = np.where(changed, q0, act)
                act0 = act.copy()
                u_int[now & changed] = 0.0
                w_cmd[~now] = 0.0
                enabled = now
                en_f[:] = now
                all_on = bool(enabled.all())
                any_on = bool(enabled.any())
                out_en[k:] = enabled
                if not any_on:
                    frc_flat[frc_idx] = free_flat
        # acceleration-limited velocity profile
        subtract(targets[k], w_cmd, out=tmp)
        maximum(tmp, c_mamax, out=tmp)
        minimum(tmp, c_amax, out=tmp)
        add(w_cmd, tmp, out=w_cmd)
        if not all_on:
            multiply(w_cmd, en_f, out=w_cmd)
        out_cmd[k] = w_cmd
        # current limit (and supply voltage) as a torque range at the wheel:
        # N (k_t i - fric) / (mean +- half s), i within the current limit and the supply line
        multiply(w0, c_iws, out=s)
        np.tanh(s, out=s)
        multiply(w0, c_kw, out=tmp)
        add(tmp, c_vr, out=hi)
        minimum(hi, c_ilim, out=hi)
        subtract(tmp, c_vr, out=lo)
        maximum(lo, c_milim, out=lo)
        multiply(s, c_tauc, out=tmp)
        if visc:
            tmp += c_visc * w0
        multiply(tmp, c_n, out=tmp)
        multiply(lim, c_nkt2, out=lim)
        subtract(hi, tmp, out=hi)
        subtract(lo, tmp, out=lo)
        multiply(s, c_half, out=tmp)
        add(c_mean, tmp, out=den)
        divide(hi, den, out=hi)
        subtract(c_mean, tmp, out=den)
        divide(lo, den, out=lo)
        maximum(hi, c_floor, out=hi)
        minimum(lo, c_mfloor, out=lo)
        if all_on:
            frc_flat[frc_idx] = lim
        elif any_on:
            frc_flat[frc_idx] = np.where(np.concatenate([enabled, enabled]), lim, free_flat)
        out_range[k] = lim
        # integral action on the position error, clamped to the torque range (anti-windup)
        subtract(act0, q0, out=tmp)
        multiply(tmp, c_kidt, out=tmp)
        add(u_int, tmp, out=u_int)
        maximum(u_int, lo, out=u_int)
        minimum(u_int, hi, out=u_int)
        multiply(w_cmd, c_kv, out=ff)
        if not all_on:
            multiply(u_int, en_f, out=u_int)
            add(ff, u_int, out=ff)
            multiply(ff, en_f, out=ff)
        else:
            add(ff, u_int, out=ff)
        out_ff[k] = ff
        # one physics step at a time, the load sensors summed over the period (divided by
        # nsub below): the mean contact force of the sample, as the current is its mean
        load_k = out_load_raw[k]
        for _ in range(nsub):
            step(model, data)
            add(load_k, sens, out=load_k)
        qpos.take(qadr, out=out_q[k + 1])
        qvel.take(dadr, out=out_w[k + 1])
        out_act[k + 1] = act
        if any_on:
            # stuck-motor protection: instantaneous current (friction aside) over the level
            # while the wheel does not turn (config.DriveTuning.stuck_speed_rad_s)
            tau_list = qfrc[dadr].tolist()  # Python's max/min beat numpy's on six numbers
            if over_any or max(tau_list) >= tau_safe or -min(tau_list) >= tau_safe:
                tau = qfrc[dadr]
                i_now = (mean_f * np.abs(tau) + half_f * s * tau) / (N * k_t)
                stuck = np.abs(out_w[k + 1]) < stuck_speed
                over = np.where(enabled & stuck & (i_now > i_trip), over + 1, 0)
                over_any = bool(over.any())
                hit = over >= n_trip
                if hit.any():
                    tripped = tripped | hit
                    out_trip[k:] = tripped
                    trip_new = True
        if frame_callback is not None:
            frame_callback(model, data, data.time - t0)  # type: ignore[operator]

    out_lo = out_range[:, :nw]
    out_hi = out_range[:, nw:]
    # winding current averaged over each control period (module docstring)
    q0 = out_q[:-1]
    q1 = out_q[1:]
    w_avg = (q1 - q0) / dt
    alpha = (out_w[1:] - out_w[:-1]) / dt
    tau = np.clip(
        kp * ((out_act[:-1] - q0) + (out_act[1:] - q1)) / 2.0 - kv * w_avg + out_ff,
        out_lo,
        out_hi,
    )
    s_avg = np.tanh(w_avg / w_s)
    x = tau - armature * alpha
    tau_m = (
        (mean_f * x + half_f * s_avg * np.abs(x)) / N
        + j_r * N * alpha
        + tau_c * s_avg
        + visc * N * w_avg
    )
    current = np.where(out_en, tau_m / k_t, 0.0)
    out_load_raw /= nsub  # (the sums of the period's physics steps above)
    foot_load = np.sqrt((out_load_raw.reshape(n, nw, n_feet, 3) ** 2).sum(axis=3)).max(axis=2)
    rig_load = (
        spec.rig_load_kg if spec.rig_load_kg > 0 else max(params.rover.wheel_load_kg.values())
    )
    static = (
        np.array([params.rover.wheel_load_kg[w] if spec.rover else rig_load for w in ids])
        * params.rover.gravity_m_s2
    )
    return TrueSignals(
        time_s=np.arange(1, n + 1, dtype=np.float64) * dt,
        current_a=current,
        angle_rad=out_q[1:].copy(),
        velocity_rad_s=out_w[1:].copy(),
        velocity_command_rad_s=out_cmd,
        enabled=out_en,
        tripped=out_trip,
        foot_load_n=foot_load,
        static_load_n=static,
    )
