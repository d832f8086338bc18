"""The supervised ceiling (``benchmarks/ceiling.py``): its features and its classifier."""

from __future__ import annotations

import dataclasses
from types import ModuleType

import numpy as np
import pytest

from rimless.bench.synthetic import synthetic_recording
from rimless.recording import MotorTrace
from tests.bench._scripts import load_script


@pytest.fixture(scope="module")
def ceiling() -> ModuleType:
    return load_script("ceiling")


def test_shifted_repeats_the_ends(ceiling: ModuleType) -> None:
    got = ceiling._shifted(np.arange(5.0), [-1, 0, 2])
    want = np.array([[0, 0, 2], [0, 1, 3], [1, 2, 4], [2, 3, 4], [3, 4, 4]], dtype=float)
    np.testing.assert_array_equal(got, want)


def test_scaled_current_does_not_see_gain_or_offset(ceiling: ModuleType) -> None:
    rec = synthetic_recording(n_samples=2_000, seed=3)
    trace = rec.motors["01"]
    other = dataclasses.replace(
        rec,
        motors={
            **rec.motors,
            "01": MotorTrace(
                current_a=0.1 * trace.current_a - 0.3,
                position_rad=trace.position_rad,
                velocity_rad_s=trace.velocity_rad_s,
                enabled=trace.enabled,
            ),
        },
    )
    np.testing.assert_allclose(
        ceiling.scaled_current(other, "01"), ceiling.scaled_current(rec, "01"), atol=1e-12
    )


def test_current_classifier_learns_a_visible_contact(ceiling: ModuleType) -> None:
    # The synthetic current is the model's contact or free current plus white noise: a
    # classifier taught on two recordings tells contact on a third almost everywhere.
    runs = [
        ceiling.prepare(f"s{seed}", synthetic_recording(n_samples=3_000, seed=seed), 3)
        for seed in range(3)
    ]
    (contact,) = ceiling.fit_predict(runs[:2], runs[2:], "current", trees=50)
    rec = runs[2].rec
    acc = np.mean([np.mean(contact[m] == rec.ground_truth_contact[m]) for m in rec.motor_ids])
    assert acc > 0.98


def test_causal_features_hold_no_later_sample(ceiling: ModuleType) -> None:
    rec = synthetic_recording(n_samples=1_000, seed=4)
    scaled = {m: ceiling.scaled_current(rec, m) for m in rec.motor_ids}
    changed = {m: x.copy() for m, x in scaled.items()}
    for x in changed.values():
        x[600:] += 5.0
    for causal, same in ((True, True), (False, False)):
        before, _, _ = ceiling.wheel_features(rec, "01", 3, scaled, causal=causal)
        after, _, _ = ceiling.wheel_features(rec, "01", 3, changed, causal=causal)
        assert np.array_equal(before[:600], after[:600]) is same
        assert not np.array_equal(before[600:], after[600:])


def test_speed_deviation_of_a_step(ceiling: ModuleType) -> None:
    rec = synthetic_recording(n_samples=1_000, seed=5)
    trace = rec.motors["01"]
    velocity = np.where(np.arange(1_000) < 600, 2.0, 2.2)
    stepped = dataclasses.replace(
        rec,
        motors={**rec.motors, "01": dataclasses.replace(trace, velocity_rad_s=velocity)},
    )
    assert trace.velocity_command_rad_s is None  # so the reference is the moving mean
    half = (ceiling.SPEED_WINDOW - 1) // 2
    causal = ceiling.speed_deviation(stepped, "01", causal=True)
    centred = ceiling.speed_deviation(stepped, "01")
    np.testing.assert_array_equal(causal[:600], 0.0)  # nothing before the step
    assert causal[600] > 0.0
    np.testing.assert_array_equal(centred[: 600 - half - 1], 0.0)
    assert centred[600 - half] < 0.0  # the centred mean sees the step coming


def test_speed_deviation_against_the_command(ceiling: ModuleType) -> None:
    rec = synthetic_recording(n_samples=500, seed=6)
    trace = rec.motors["01"]
    command = trace.velocity_rad_s - 0.1 * np.sign(trace.velocity_rad_s)
    commanded = dataclasses.replace(
        rec,
        motors={**rec.motors, "01": dataclasses.replace(trace, velocity_command_rad_s=command)},
    )
    scale = np.median(np.abs(trace.velocity_rad_s))
    np.testing.assert_allclose(ceiling.speed_deviation(commanded, "01"), 0.1 / scale)
