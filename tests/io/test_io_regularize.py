"""Timing policy: jitter and short gaps resampled with a validity mask, long gaps split."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from rimless.io import long_gap_note, regularize, timing_report
from rimless.recording import MotorTrace, Recording

MakeRecording = Callable[..., Recording]


def _rec(t: np.ndarray) -> Recording:
    motor = MotorTrace(
        current_a=2.0 * t + 1.0,
        position_rad=3.0 * t,
        velocity_rad_s=np.full(t.size, 3.0),
        enabled=np.ones(t.size, dtype=bool),
    )
    return Recording(
        time_s=t,
        sample_rate_hz=100.0,
        motors={"01": motor},
        ground_truth_contact={"01": (t > 0.2).astype(np.uint8)},
    )


def test_regular_recording_is_unchanged(make_recording: MakeRecording) -> None:
    rec = make_recording(50)
    (out,) = regularize(rec)
    assert out is rec
    assert timing_report(rec).regular


def test_jitter_is_resampled_and_valid() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(100) / 100.0 + rng.uniform(-0.002, 0.002, size=100)
    t[0] = 0.0
    (out,) = regularize(_rec(t))
    np.testing.assert_allclose(out.time_s, np.arange(out.time_s.size) / 100.0, atol=1e-12)
    # a linear signal is resampled exactly
    np.testing.assert_allclose(out.motors["01"].current_a, 2.0 * out.time_s + 1.0, atol=1e-12)
    assert out.valid is None  # every grid sample has a recorded neighbour
    report = timing_report(_rec(t))
    assert not report.regular
    assert report.max_jitter_s <= 0.004 + 1e-12


def test_short_gap_is_filled_and_marked_invalid() -> None:
    t = np.delete(np.arange(50) / 100.0, [20, 21, 22])
    (out,) = regularize(_rec(t))
    assert len(out) == 50
    assert out.valid is not None
    np.testing.assert_array_equal(np.flatnonzero(~out.valid), [20, 21, 22])
    np.testing.assert_allclose(out.motors["01"].position_rad, 3.0 * out.time_s, atol=1e-12)
    assert timing_report(_rec(t)).n_gaps == 1


def test_long_gap_splits_and_never_interpolates_across() -> None:
    t = np.r_[np.arange(30) / 100.0, 1.0 + np.arange(30) / 100.0]
    segments = regularize(_rec(t), max_gap_s=0.1)
    assert [len(s) for s in segments] == [30, 30]
    assert segments[0].time_s[-1] == pytest.approx(0.29)
    assert segments[1].time_s[0] == pytest.approx(1.0)
    assert [s.attrs["segment_index"] for s in segments] == [0, 1]
    # with a larger max gap the same recording is one segment, filled and masked
    (one,) = regularize(_rec(t), max_gap_s=1.0)
    assert one.valid is not None
    assert int(np.count_nonzero(~one.valid)) == len(one) - 60


def test_bad_max_gap() -> None:
    with pytest.raises(ValueError, match="max_gap_s"):
        regularize(_rec(np.arange(5) / 100.0), max_gap_s=0.001)


def test_long_gap_note_names_only_steps_over_the_limit() -> None:
    """Jitter and a dropped sample or two get no note; a step over the limit (default 10
    nominal periods) does, with its length and where it is."""
    rng = np.random.default_rng(1)
    t = np.arange(200) / 100.0 + rng.uniform(-0.002, 0.002, size=200)
    t = np.delete(t, [50, 51])  # two dropped samples: a step of 0.03 s
    assert long_gap_note(_rec(t)) is None
    t[120:] += 0.5
    note = long_gap_note(_rec(t))
    assert note is not None
    assert note.startswith("1 time step(s) longer than 0.1 s (the longest 0.51 s, after t = 1.2")
    assert "rimless convert --regularize" in note
    assert long_gap_note(_rec(t), max_gap_s=1.0) is None
