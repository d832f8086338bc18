"""Fixtures for the io tests: recordings with every optional signal, and a full comparison."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from rimless.recording import MotorTrace, Recording

__all__ = ["make_recording", "same_recording"]

MakeRecording = Callable[..., Recording]
SameRecording = Callable[..., None]


def _make_recording(
    n: int = 60, *, seed: int = 0, full: bool = True, t0: float = 0.0, ids: tuple[str, ...] = ()
) -> Recording:
    """A recording with every optional signal (``full``) on a 100 Hz grid."""
    rng = np.random.default_rng(seed)
    t = t0 + np.arange(n) / 100.0
    ids = ids or ("01", "02", "03", "04", "05", "06")
    motors = {
        m: MotorTrace(
            current_a=rng.normal(scale=0.3, size=n),
            position_rad=np.cumsum(rng.normal(scale=0.02, size=n)) + 10.0,
            velocity_rad_s=rng.normal(loc=2.0, size=n),
            enabled=(rng.random(n) > 0.1) if full else None,
            velocity_command_rad_s=np.full(n, 2.0) if full else None,
        )
        for m in ids
    }
    if not full:
        return Recording(time_s=t, sample_rate_hz=100.0, motors=motors, source="test")
    return Recording(
        time_s=t,
        sample_rate_hz=100.0,
        motors=motors,
        contact={m: (rng.random(n) > 0.5).astype(np.uint8) for m in ids},
        contact_probability={m: rng.random(n).astype(np.float32).astype(np.float64) for m in ids},
        ground_truth_contact={m: (rng.random(n) > 0.5).astype(np.uint8) for m in ids},
        valid=rng.random(n) > 0.05,
        attrs={"case": "flat", "speed_rad_s": 2.0, "seed": seed, "simulated": True},
        source="test",
    )


def _assert_same_recording(a: Recording, b: Recording, *, time_atol: float = 0.0) -> None:
    """Every sample of every signal equal (time within ``time_atol``)."""
    assert len(a) == len(b)
    np.testing.assert_allclose(a.time_s, b.time_s, rtol=0, atol=time_atol)
    assert a.motor_ids == b.motor_ids
    for m in a.motor_ids:
        ta, tb = a.motors[m], b.motors[m]
        np.testing.assert_array_equal(ta.current_a, tb.current_a)
        np.testing.assert_array_equal(ta.position_rad, tb.position_rad)
        np.testing.assert_array_equal(ta.velocity_rad_s, tb.velocity_rad_s)
        for x, y in (
            (ta.enabled, tb.enabled),
            (ta.velocity_command_rad_s, tb.velocity_command_rad_s),
        ):
            assert (x is None) == (y is None)
            if x is not None:
                np.testing.assert_array_equal(x, y)
    for ga, gb in (
        (a.contact, b.contact),
        (a.contact_probability, b.contact_probability),
        (a.ground_truth_contact, b.ground_truth_contact),
    ):
        assert sorted(ga) == sorted(gb)
        for m in ga:
            np.testing.assert_array_equal(ga[m], gb[m])
    assert (a.valid is None) == (b.valid is None)
    if a.valid is not None:
        np.testing.assert_array_equal(a.valid, b.valid)


@pytest.fixture
def make_recording() -> MakeRecording:
    """``make_recording(n=60, *, seed=0, full=True, t0=0.0, ids=())``."""
    return _make_recording


@pytest.fixture
def same_recording() -> SameRecording:
    """``same_recording(a, b, *, time_atol=0.0)`` asserts every sample equal."""
    return _assert_same_recording
