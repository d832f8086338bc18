"""The thesis-loop baseline agrees with the vectorised building blocks on the same input."""

from __future__ import annotations

from types import ModuleType
from typing import Any

import numpy as np
import pytest

from rimless.bench.synthetic import synthetic_recording
from rimless.detect import Calibration, ThesisSettings, calibrate, detect, short_contact_filter
from rimless.model import VARIANTS, expected_currents, wheel_inertia
from rimless.params import load_params
from rimless.signal import finite_difference_acceleration, savgol_smooth
from rimless.sim import simulate


@pytest.mark.parametrize("variant", VARIANTS)
def test_wheel_inertia_matches_model(thesis_loop: ModuleType, variant: str) -> None:
    params = load_params()
    want = wheel_inertia(params.geometry, params.masses, variant=variant).wheel_inertia_kg_m2
    got = thesis_loop.wheel_inertia_kg_m2(params, variant=variant)
    assert got == pytest.approx(want, rel=1e-12)


def test_savgol_loop_matches_scipy_including_edges(thesis_loop: ModuleType) -> None:
    x = np.random.default_rng(3).standard_normal(400)
    got = np.array(thesis_loop.savgol_loop(x.tolist(), window=51, order=4))
    np.testing.assert_allclose(got, savgol_smooth(x, window=51, order=4), atol=1e-9)


@pytest.mark.parametrize("variant", VARIANTS)
def test_expected_currents_loop_matches_model(thesis_loop: ModuleType, variant: str) -> None:
    params = load_params()
    trace = synthetic_recording(n_samples=1500, motor_ids=("04",)).motors["04"]
    phi = trace.position_rad - 2.0  # both signs of phi (the thesis variant divides by it)
    acc = finite_difference_acceleration(trace.velocity_rad_s, dt_s=0.01)
    settings = thesis_loop.LoopSettings(variant=variant)
    free, contact = thesis_loop.expected_currents_loop(
        phi.tolist(),
        trace.velocity_rad_s.tolist(),
        acc.tolist(),
        params=params,
        wheel_load_kg=4.5,
        settings=settings,
    )
    model = expected_currents(
        params,
        angle_rad=phi,
        velocity_rad_s=trace.velocity_rad_s,
        acceleration_rad_s2=acc,
        wheel_load_kg=4.5,
        variant=variant,
    )
    np.testing.assert_allclose(free, model.free_a, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(contact, model.contact_a, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize(("threshold", "verification"), [(1, 1), (3, 3), (5, 8), (10, 10)])
def test_short_contact_loop_matches_vectorised(
    thesis_loop: ModuleType, threshold: int, verification: int
) -> None:
    rng = np.random.default_rng(threshold * 100 + verification)
    runs = rng.integers(1, 8, 800)
    x = np.repeat(np.arange(runs.size) % 2, runs)[:2000].astype(np.uint8)
    got = thesis_loop.short_contact_filter_loop(
        x.tolist(), threshold=threshold, verification=verification
    )
    want = short_contact_filter(
        x, contact_threshold_samples=threshold, verification_samples=verification
    )
    np.testing.assert_array_equal(got, want)
    if threshold > 2:
        assert int(np.sum(x)) > int(np.sum(got))  # the filter did remove something


def _loop_wheels(thesis_loop: ModuleType, calibration: Calibration, source: str) -> dict[str, Any]:
    wheels = {}
    for motor_id, w in calibration.wheels.items():
        ref = calibration.angle_reference(motor_id, source)
        wheels[motor_id] = thesis_loop.LoopWheel(
            gain=w.gain,
            offset_a=w.offset_a,
            coulomb_friction_nm=w.coulomb_friction_nm,
            viscous_friction_nm_s_per_rad=w.viscous_friction_nm_s_per_rad,
            angle_reference_rad=w.angle_reference_rad if ref is None else ref,
        )
    return wheels


def test_loop_agrees_with_the_vectorised_pipeline(thesis_loop: ModuleType) -> None:
    params = load_params()
    recording = simulate("rover-tripod", duration_s=8.0, seed=3)
    calibration = calibrate([recording], params=params).calibration
    result = detect(recording, method="calculated", calibration=calibration, params=params)
    t = ThesisSettings()
    settings = thesis_loop.LoopSettings(
        window=t.window,
        order=t.order,
        horizon_samples=t.horizon_samples,
        short_contact_samples=t.contact_threshold_samples,
        verification_samples=t.verification_samples,
    )
    got = thesis_loop.thesis_loop(
        recording,
        wheels=_loop_wheels(thesis_loop, calibration, recording.source),
        params=params,
        settings=settings,
    )
    n_total = 0
    n_differ = 0
    for motor_id in recording.motor_ids:
        want = np.asarray(result.contact[motor_id])
        loop = np.asarray(got[motor_id], dtype=np.uint8)
        n_total += want.size
        n_differ += int(np.count_nonzero(loop != want))
        assert 0 < int(want.sum()) < want.size  # a real mixture of contact and free
    # Identical up to near-ties of the window sums (summation order, SG rounding ~1e-12).
    assert n_differ <= n_total // 1000
