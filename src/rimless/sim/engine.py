"""Running a scene: MuJoCo physics between 100 Hz control steps of the six (or one) drives.

Between two control steps MuJoCo integrates ``substeps`` physics steps in one call (no Python
per physics step). The fast parts of the drive live in MuJoCo: the position reference is the
integral of the velocity command (an integrator actuator), position and velocity feedback are
its affine bias (velocity feedback implicit, so stable at any gain), and the hinge's actuator
force range is the current limit. The control step (vectorised numpy over all drives) does the
rest: the acceleration-limited velocity profile, the integral action, enable and disable, the
current limit in the direction of power flow, the winding current averaged over the period,
and the over-current protection.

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
        foot_load_n: (samples, wheels) largest contact force on any foot of the wheel, N.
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
    sensor_idx = (sensor_adr[:, None] + np.arange(3)[None, :]).reshape(nw, n_feet, 3)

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

    # initial state: wheels at their angles, drives off (gearbox holding)
    data.qpos[qadr] = initial_angle_rad
    mujoco.mj_forward(model, data)
    data.act[act_adr] = data.qpos[qadr]

    gain = model.actuator_gainprm
    bias = model.actuator_biasprm
    frc = model.jnt_actfrcrange

    def set_mode(on: BoolArray) -> None:
        gain[a_pos, 0] = np.where(on, kp, k_hold)
        bias[a_pos, 1] = -gain[a_pos, 0]
        bias[a_pos, 2] = np.where(on, -kv, -d_hold)

    off = np.zeros(nw, dtype=bool)
    set_mode(off)
    frc[hinges, 0] = -big
    frc[hinges, 1] = big
    data.ctrl[:] = 0.0
    for _ in range(max(0, round(settle_s / dt))):
        mujoco.mj_step(model, data, nstep=nsub)
    data.act[act_adr] = data.qpos[qadr]

    n = schedule.enable.shape[0]
    out_q = np.zeros((n + 1, nw))
    out_w = np.zeros((n + 1, nw))
    out_act = np.zeros((n + 1, nw))
    out_ff = np.zeros((n, nw))
    out_lo = np.zeros((n, nw))
    out_hi = np.zeros((n, nw))
    out_cmd = np.zeros((n, nw))
    out_en = np.zeros((n, nw), dtype=bool)
    out_trip = np.zeros((n, nw), dtype=bool)
    out_load_raw = np.zeros((n, nw * n_feet * 3))
    sensor_idx_flat = sensor_idx.ravel()

    w_cmd = np.zeros(nw)
    u_int = np.zeros(nw)
    tripped = np.zeros(nw, dtype=bool)
    over = np.zeros(nw, dtype=np.int64)
    enabled = off.copy()
    en_f = np.zeros(nw)  # enabled as 0.0 / 1.0
    targets = schedule.velocity_target_rad_s
    enable_cmd = schedule.enable
    i_lim = d.current_limit_a
    # the over-current protection sees the instantaneous winding current; |I| > I_trip when
    # |tau| exceeds these wheel-side torques (motoring, back-driven), friction aside
    i_trip = d.overcurrent_trip_a
    v_over_r = d.supply_voltage_v / d.terminal_resistance_ohm
    kw_over_r = k_t * N / d.terminal_resistance_ohm
    t0 = data.time
    qpos = data.qpos
    qvel = data.qvel
    act = data.act
    ctrl = data.ctrl
    qfrc = data.qfrc_actuator
    sens = data.sensordata
    out_q[0] = qpos[qadr]
    out_w[0] = qvel[dadr]
    out_act[0] = act[act_adr]
    s = np.zeros(nw)
    tmp = np.zeros(nw)
    i_hi = np.zeros(nw)
    i_lo = np.zeros(nw)
    hi = np.zeros(nw)
    lo = np.zeros(nw)
    step = mujoco.mj_step
    for k in range(n):
        q0 = out_q[k]
        w0 = out_w[k]
        now = enable_cmd[k] & ~tripped
        if (now != enabled).any():
            changed = now != enabled
            set_mode(now)
            act[act_adr] = np.where(changed, q0, act[act_adr])
            u_int[now & changed] = 0.0
            w_cmd[~now] = 0.0
            enabled = now
            en_f[:] = now
            frc[hinges, 0] = np.where(enabled, lo, -big)
            frc[hinges, 1] = np.where(enabled, hi, big)
        act0 = act[act_adr]
        # acceleration-limited velocity profile
        np.subtract(targets[k], w_cmd, out=tmp)
        np.clip(tmp, -a_max, a_max, out=tmp)
        w_cmd += tmp
        w_cmd *= en_f
        # current limit (and supply voltage) as a torque range at the wheel
        np.multiply(w0, 1.0 / w_s, out=s)
        np.tanh(s, out=s)
        np.multiply(w0, -kw_over_r, out=tmp)
        np.add(tmp, v_over_r, out=i_hi)
        np.minimum(i_hi, i_lim, out=i_hi)
        np.subtract(tmp, v_over_r, out=i_lo)
        np.maximum(i_lo, -i_lim, out=i_lo)
        np.multiply(s, tau_c, out=tmp)
        if visc:
            tmp += visc * N * w0
        # hi = N (k_t i_hi - fric) / (mean + half s), lo likewise with (mean - half s)
        np.multiply(i_hi, N * k_t, out=hi)
        hi -= N * tmp
        np.multiply(i_lo, N * k_t, out=lo)
        lo -= N * tmp
        np.multiply(s, half_f, out=tmp)
        hi /= mean_f + tmp
        lo /= mean_f - tmp
        np.maximum(hi, 0.05, out=hi)
        np.minimum(lo, -0.05, out=lo)
        if enabled.all():
            frc[hinges, 0] = lo
            frc[hinges, 1] = hi
            ctrl[a_pos] = w_cmd
        elif enabled.any():
            frc[hinges, 0] = np.where(enabled, lo, -big)
            frc[hinges, 1] = np.where(enabled, hi, big)
            ctrl[a_pos] = w_cmd
        else:
            ctrl[a_pos] = 0.0
        # integral action on the position error, clamped to the torque range (anti-windup)
        np.subtract(act0, q0, out=tmp)
        tmp *= ki * dt
        u_int += tmp
        np.clip(u_int, lo, hi, out=u_int)
        u_int *= en_f
        np.multiply(w_cmd, kv, out=tmp)
        tmp += u_int
        tmp *= en_f
        ctrl[a_ff] = tmp
        out_ff[k] = tmp
        out_lo[k] = lo
        out_hi[k] = hi
        step(model, data, nstep=nsub)
        out_q[k + 1] = qpos[qadr]
        out_w[k + 1] = qvel[dadr]
        out_act[k + 1] = act[act_adr]
        out_cmd[k] = w_cmd
        out_en[k] = enabled
        out_load_raw[k] = sens[sensor_idx_flat]
        if enabled.any():
            # over-current protection on the instantaneous current (friction aside)
            tau_now = qfrc[dadr]
            i_now = (mean_f * np.abs(tau_now) + half_f * s * tau_now) / (N * k_t)
            over = np.where(enabled & (i_now > i_trip), over + 1, 0)
            if (over >= n_trip).any():
                tripped = tripped | (over >= n_trip)
        out_trip[k] = tripped
        if frame_callback is not None:
            frame_callback(model, data, data.time - t0)  # type: ignore[operator]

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
