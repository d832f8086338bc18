"""The sensor model and the contact hysteresis, on synthetic true signals."""

from __future__ import annotations

import numpy as np
import pytest

from rimless.sim import SensorModel
from rimless.sim.engine import contact_with_hysteresis
from rimless.sim.sensor import measure


def _true(n: int = 2000) -> dict[str, np.ndarray]:
    t = np.arange(1, n + 1) * 0.01
    en = np.zeros((n, 2), dtype=bool)
    en[100:-100] = True
    current = np.where(en, 1.0 + 0.5 * np.sin(t)[:, None], 0.0)
    angle = 3.0 + 2.0 * t[:, None] * np.ones((1, 2))
    return {
        "time_s": t,
        "current_a": current,
        "angle_rad": angle,
        "velocity_rad_s": np.full((n, 2), 2.0),
        "enabled": en,
    }


def test_ideal_sensor_is_exact() -> None:
    true = _true()
    out = measure(
        **true,
        gear_ratio=66.0,
        sensor=SensorModel.ideal(),
        current_gain=1.0,
        rng=np.random.default_rng(0),
    )
    np.testing.assert_array_equal(out.current_a, true["current_a"])
    np.testing.assert_allclose(out.position_rad + out.angle_reference_rad, true["angle_rad"])
    np.testing.assert_allclose(out.time_s, true["time_s"] - true["time_s"][0])
    assert out.keep.shape[0] == 2000


def test_gain_offset_and_standby() -> None:
    true = _true()
    sensor = SensorModel(
        noise_std_a=0.0,
        ripple_a=0.0,
        init_spike_a=0.0,
        release_spike_a=0.0,
        standby_noise_std_a=0.0,
        gain_spread=0.0,
        drop_probability=0.0,
    )
    out = measure(
        **true, gear_ratio=66.0, sensor=sensor, current_gain=0.1, rng=np.random.default_rng(1)
    )
    en = true["enabled"]
    resid = out.current_a[en] - 0.1 * true["current_a"][en]
    assert np.all(resid < -0.01)  # the offset, only while powered
    assert np.all(out.current_a[~en] == 0.0)  # standby current near zero
    np.testing.assert_allclose(out.offset_a, resid.reshape(-1, 2)[0])


def test_randomised_figures_vary_per_seed_and_drops_leave_gaps() -> None:
    a = SensorModel.randomised(np.random.default_rng(1))
    b = SensorModel.randomised(np.random.default_rng(2))
    assert a != b
    assert -0.07 <= a.offset_a <= -0.01
    true = _true()
    out = measure(
        **true,
        gear_ratio=66.0,
        sensor=SensorModel(drop_probability=0.01),
        current_gain=1.0,
        rng=np.random.default_rng(3),
    )
    assert 0 < 2000 - out.keep.shape[0] < 60
    assert np.all(np.diff(out.time_s) > 0)
    assert np.max(np.diff(out.time_s)) > 0.015  # a dropped sample leaves a gap


def _oracle(load: np.ndarray, on: float, off: float) -> np.ndarray:
    state = 0.0
    out = np.zeros_like(load)
    for i, x in enumerate(load):
        if x > on:
            state = 1.0
        elif x < off:
            state = 0.0
        out[i] = state
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hysteresis_matches_a_loop(seed: int) -> None:
    rng = np.random.default_rng(seed)
    load = np.cumsum(rng.normal(0.0, 1.0, (500, 3)), axis=0)
    got = contact_with_hysteresis(
        load, on_n=np.array([2.0, 0.0, 5.0]), off_n=np.array([1.0, -3.0, 5.0])
    )
    for j, (on, off) in enumerate([(2.0, 1.0), (0.0, -3.0), (5.0, 5.0)]):
        np.testing.assert_array_equal(got[:, j], _oracle(load[:, j], on, off))
