"""The engine's bookkeeping against independent oracles: contacts, loads, drive protection."""

from __future__ import annotations

from typing import Any

import numpy as np

from rimless.params import load_params
from rimless.sim import Compliance, DriveTuning, Integration, SensorModel, simulate
from rimless.sim._mujoco import import_mujoco
from rimless.sim.cases import CaseSetup, build_case
from rimless.sim.engine import build_model, run_scene
from rimless.sim.terrain import rough_terrain

PARAMS = load_params()
IDEAL = SensorModel.ideal()


def _setup(case: str, *, duration_s: float, seed: int, compliance: Compliance) -> CaseSetup:
    return build_case(
        case,
        params=PARAMS,
        gait=None,
        speed_rad_s=2.0,
        duration_s=duration_s,
        terrain=None,
        seed=seed,
        dt=0.01,
        compliance=compliance,
        rng=np.random.default_rng(seed),
    )


def test_only_feet_touch_the_ground_with_the_compliance_contact_parameters() -> None:
    mujoco = import_mujoco()
    compliance = Compliance(foot_friction=0.8, foot_timeconst_s=0.012)
    setup = _setup("rover-rough", duration_s=1.0, seed=2, compliance=compliance)
    model = build_model(
        PARAMS,
        setup.spec,
        compliance=compliance,
        integration=Integration(),
    )
    data = mujoco.MjData(model)
    assert not model.geom_contype.any()
    assert not model.geom_conaffinity.any()
    mujoco.mj_step(model, data, nstep=300)  # the rover drops onto the terrain
    assert data.ncon >= 6
    for i in range(data.ncon):
        names = {
            mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in data.contact.geom[i]
        }
        assert "ground" in names
        assert any(str(name).startswith("foot_") for name in names)
    np.testing.assert_array_equal(data.contact.friction[: data.ncon, :2], 0.8)
    np.testing.assert_array_equal(data.contact.solref[: data.ncon, 0], 0.012)
    assert np.all(data.contact.dim[: data.ncon] == 3)


def _foot_forces(mujoco: Any, model: Any, data: Any, n_wheels: int) -> np.ndarray:
    # independent of the load sensors: net world force per foot from mj_contactForce
    ids = PARAMS.rover.wheel_ids
    net = np.zeros((n_wheels, PARAMS.geometry.spoke_count, 3))
    f = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        mujoco.mj_contactForce(model, data, i, f)
        world = con.frame.reshape(3, 3).T @ f[:3]
        for g in con.geom:
            name = str(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g))
            if name.startswith("foot_"):
                _, wheel_id, k = name.split("_")
                net[ids.index(wheel_id), int(k)] += world
    return net


def test_foot_loads_are_the_mean_contact_forces_over_each_sample(monkeypatch: Any) -> None:
    # the oracle: the contact forces after every physics step of the recording (MuJoCo's
    # mj_step wrapped; the settling steps come in one call of several steps each), averaged
    # over the sample's steps, per foot, then the largest foot's norm
    mujoco = import_mujoco()
    compliance = Compliance()
    integration = Integration()
    setup = _setup("rover-rough", duration_s=1.5, seed=3, compliance=compliance)
    n_wheels = len(PARAMS.rover.wheel_ids)
    per_step: list[np.ndarray] = []
    real_step = mujoco.mj_step

    def step(model: Any, data: Any, nstep: int = 1) -> None:
        real_step(model, data, nstep)
        if nstep == 1:
            per_step.append(_foot_forces(mujoco, model, data, n_wheels))

    monkeypatch.setattr(mujoco, "mj_step", step)
    true = run_scene(
        PARAMS,
        setup.spec,
        setup.schedule,
        initial_angle_rad=setup.initial_angle_rad,
        compliance=compliance,
        tuning=DriveTuning(),
        integration=integration,
        settle_s=0.5,
    )
    nsub = integration.substeps
    steps = np.array(per_step)
    assert steps.shape[0] == nsub * true.time_s.size
    mean = steps.reshape(true.time_s.size, nsub, n_wheels, -1, 3).mean(axis=1)
    loads = np.linalg.norm(mean, axis=3).max(axis=2)
    assert loads.max() > 20.0  # the feet do carry the rover
    np.testing.assert_allclose(true.foot_load_n, loads, rtol=1e-9, atol=1e-9)
    # and the end-of-period contact force is not what is recorded (the test can tell them)
    last = np.linalg.norm(steps[nsub - 1 :: nsub], axis=3).max(axis=2)
    assert np.abs(last - loads).max() > 1.0


def test_the_ground_truth_has_no_one_sample_air_gaps_from_contact_chatter() -> None:
    # the synchronous gait at 5 rad/s: the feet chatter from one physics step to the next at
    # each impact; the per-sample truth (mean load over the sample) sees the stance, not the
    # chatter (an end-of-period reading: about three one-sample gaps per air phase; averaged,
    # 0-0.15 per air phase over seeds 1-8, real bounces of a whole sample)
    rec = simulate("rover-sync", speed_rad_s=5.0, duration_s=10.0, seed=3)
    assert rec.attrs["contact_load"] == "mean over the sample's physics steps"
    gaps = 0
    air_phases = 0
    for m in rec.motor_ids:
        contact = rec.ground_truth_contact[m].astype(np.int8)
        edges = np.diff(contact)
        starts = np.flatnonzero(edges == -1) + 1
        ends = np.flatnonzero(edges == 1) + 1
        for a in starts:
            later = ends[ends > a]
            if later.size == 0:
                continue
            if later[0] - a == 1:
                gaps += 1
            else:
                air_phases += 1
    assert air_phases >= 60
    assert gaps <= 0.25 * air_phases


def _longest_run(mask: np.ndarray) -> int:
    edges = np.diff(np.r_[0, mask.astype(np.int8), 0])
    starts, ends = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    return int((ends - starts).max()) if starts.size else 0


def test_a_heavily_loaded_wheel_that_keeps_walking_is_not_switched_off() -> None:
    # three times the wheel load at 0.5 rad/s: the vault needs more than the trip level for
    # far longer than the trip delay, but the wheel turns, so the stuck-motor protection waits
    kwargs: dict[str, object] = {
        "duration_s": 5.0,
        "speed_rad_s": 0.5,
        "seed": 4,
        "load_scale": 3.0,
        "sensor": IDEAL,
    }
    rec = simulate("wheel-flat", **kwargs)  # type: ignore[arg-type]
    current = rec.motors["01"].current_a
    delay = round(DriveTuning().trip_delay_s * rec.sample_rate_hz)
    assert _longest_run(current > PARAMS.drive.overcurrent_trip_a) > 1.5 * delay
    assert rec.attrs["tripped_01"] is False
    # a protection on the current alone would have switched it off
    blind = simulate("wheel-flat", tuning=DriveTuning(stuck_speed_rad_s=1e9), **kwargs)  # type: ignore[arg-type]
    assert blind.attrs["tripped_01"] is True


def test_coarse_terrain_cells_keep_the_roughness_statistics() -> None:
    for seed in (0, 1):
        fine = rough_terrain(seed, cell_m=0.05)
        coarse = rough_terrain(seed)
        stats = []
        for hf in (fine, coarse):
            h = hf.heights_m
            cell = 2.0 * hf.half_size_m / (h.shape[0] - 1)
            lag = round(0.4 / cell)
            hh = h - h.mean()
            stats.append(
                (
                    float(h.std()),
                    float((np.diff(h, axis=1) / cell).std()),
                    float((hh[:, :-lag] * hh[:, lag:]).mean() / (hh**2).mean()),
                )
            )
        (rms_f, slope_f, ac_f), (rms_c, slope_c, ac_c) = stats
        assert coarse.heights_m.shape[0] < fine.heights_m.shape[0]
        assert abs(rms_c - rms_f) < 0.03 * rms_f
        assert abs(slope_c - slope_f) < 0.1 * slope_f
        assert abs(ac_c - ac_f) < 0.05
