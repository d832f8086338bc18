"""The vectorised thesis pipeline: offline shortcuts equal the streaming cores bit for bit,
window sums and the model over all motors at once, online self-calibration chunk-free."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from rimless.detect import (
    CalculatedCore,
    StreamOutput,
    ThesisBackEnd,
    ThesisSettings,
    WheelCalibration,
    calibrate,
    calibrated_currents,
    detect,
    stream_input,
)
from rimless.detect import calibration as calibration_module
from rimless.detect import thesis as thesis_module
from rimless.detect.adaptive import OnlineCalibrator
from rimless.detect.calibration import calibrated_currents_columns
from rimless.detect.synthetic import synthetic_recording
from rimless.detect.thesis import OFFLINE_MAX_THREADS, ThesisFrontEnd, offline_threads, window_sums
from rimless.params import load_params

PARAMS = load_params(None)
REC = synthetic_recording(gait="sync", duration_s=8.0, seed=4, gain=0.1, noise_fraction=0.05)
IDS = REC.motor_ids


@pytest.mark.parametrize("width", [1, 2, 3, 7, 21, 32])
def test_window_sums_against_a_plain_sum(width: int) -> None:
    x = np.random.default_rng(width).standard_normal((300, 2))
    want = np.array([x[i : i + width].sum(axis=0) for i in range(300 - width + 1)])
    np.testing.assert_allclose(window_sums(x, width), want, rtol=0, atol=1e-12)
    # the same window gives the same bits wherever it sits
    np.testing.assert_array_equal(window_sums(x[5:], width), window_sums(x, width)[5:])


def _rows(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(n)
    cur = rng.standard_normal((n, 3))
    free = rng.standard_normal((n, 3)) * 0.5
    contact = free + 1.0
    enabled = rng.random((n, 3)) > 0.05
    return cur, free, contact, enabled


@pytest.mark.parametrize("method", ["static", "calculated"])
@pytest.mark.parametrize("n", [20, 25, 9000, 20_000])
def test_back_end_whole_equals_stream_and_flush(method: str, n: int) -> None:
    rows = _rows(n)
    bounds = (np.full(3, -0.5), np.full(3, 0.5))
    s = ThesisSettings()
    stream = ThesisBackEnd(method, s, bounds=bounds)
    out = stream.process(*rows)
    tail = stream.flush()
    d = stream.delay_samples
    want = np.concatenate([out.contact[d:], tail.contact])[:n]
    got = ThesisBackEnd(method, s, bounds=bounds).whole(*rows)
    np.testing.assert_array_equal(got.contact, want)
    np.testing.assert_array_equal(got.free_current_a, rows[1])


def test_calculated_core_whole_equals_stream() -> None:
    cur, free, contact, _ = _rows(20_000)
    core = CalculatedCore(10)
    rows = core.process(cur, free, contact)
    want = np.concatenate([rows[10:], core.flush(3)])
    np.testing.assert_array_equal(CalculatedCore(10).whole(cur, free, contact), want)


def test_model_over_all_motors_is_bit_identical_per_motor() -> None:
    block = stream_input(REC)
    wheels = [WheelCalibration(gain=0.1 + 0.01 * j, offset_a=0.02 * j) for j in range(len(IDS))]
    phi = block.position_rad + 0.3
    acc = np.gradient(block.velocity_rad_s, axis=0) * 100.0
    for variant in ("physical", "thesis"):
        free, contact = calibrated_currents_columns(
            PARAMS,
            IDS,
            wheels,
            angle_rad=phi,
            velocity_rad_s=block.velocity_rad_s,
            acceleration_rad_s2=acc,
            variant=variant,
        )
        for j, mid in enumerate(IDS):
            f, c = calibrated_currents(
                PARAMS,
                mid,
                wheels[j],
                angle_rad=np.ascontiguousarray(phi[:, j]),
                velocity_rad_s=np.ascontiguousarray(block.velocity_rad_s[:, j]),
                acceleration_rad_s2=np.ascontiguousarray(acc[:, j]),
                variant=variant,
            )
            np.testing.assert_array_equal(free[:, j], f)
            np.testing.assert_array_equal(contact[:, j], c)


@pytest.mark.parametrize("method", ["static", "calculated"])
def test_offline_in_threads_is_bit_identical_to_one_thread(
    method: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    # a long recording's front end runs in threads, each on its own share of the filter's
    # blocks with its own model work arrays: the same decisions and traces, bit for bit
    # (240 s: six overlap-save blocks in three groups, one for each thread)
    rec = synthetic_recording(gait="tripod", duration_s=240.0, seed=9, gain=0.1)
    cal = calibrate([rec], params=PARAMS).calibration
    monkeypatch.setattr(thesis_module, "offline_threads", lambda rows: 1)
    one = detect(rec, method=method, params=PARAMS, calibration=cal)
    used: list[int] = []

    def three(rows: int) -> int:
        used.append(rows)
        return 3

    monkeypatch.setattr(thesis_module, "offline_threads", three)
    many = detect(rec, method=method, params=PARAMS, calibration=cal)
    assert used  # the threaded path ran
    for mid in rec.motor_ids:
        np.testing.assert_array_equal(many.contact[mid], one.contact[mid])
        for trace in ("filtered_current_a", "free_current_a", "contact_current_a"):
            np.testing.assert_array_equal(
                getattr(many.traces[mid], trace), getattr(one.traces[mid], trace)
            )


def test_offline_threads_only_for_long_recordings() -> None:
    assert offline_threads(0) == 1
    assert offline_threads(thesis_module.OFFLINE_THREAD_ROWS - 1) == 1
    assert 1 <= offline_threads(10**9) <= OFFLINE_MAX_THREADS


def test_grid_on_a_subset_finds_the_full_grid_reference(monkeypatch: pytest.MonkeyPatch) -> None:
    full = calibrate([REC], params=PARAMS).calibration
    monkeypatch.setattr(calibration_module, "GRID_SUBSET_SAMPLES", 300)
    monkeypatch.setattr(calibration_module, "GRID_SUBSET_BLOCKS", 6)
    sub = calibrate([REC], params=PARAMS).calibration
    for mid in IDS:
        assert sub.angle_reference(mid, REC.source) == full.angle_reference(mid, REC.source)
        assert sub.wheels[mid].gain == full.wheels[mid].gain


def _online(method: str) -> tuple[ThesisFrontEnd, ThesisBackEnd]:
    s = ThesisSettings()
    cal = OnlineCalibrator(
        PARAMS,
        IDS,
        variant="physical",
        warmup_samples=s.warmup_samples,
        block_samples=s.adapt_block_samples,
        half_life_samples=s.adapt_half_life_samples,
        static_half_width=s.static_half_width,
    )
    front = ThesisFrontEnd(
        PARAMS,
        IDS,
        [WheelCalibration() for _ in IDS],
        np.zeros(len(IDS)),
        settings=s,
        variant="physical",
        delta_s=0.01,
        calibrator=cal,
    )
    zeros = np.zeros(len(IDS))
    return front, ThesisBackEnd(method, s, bounds=(zeros, zeros))


@pytest.mark.parametrize("method", ["static", "calculated"])
@pytest.mark.parametrize("cuts", [[1, 2, 3, 49, 50, 51, 333], [7, 120, 121, 500]])
def test_online_self_calibration_chunked_equals_whole(method: str, cuts: list[int]) -> None:
    block = stream_input(REC)
    front, back = _online(method)
    rows = front.stream(block)
    assert front.last_tube is not None
    whole = back.process(*rows, lower_a=front.last_tube[0], upper_a=front.last_tube[1])
    front, back = _online(method)
    parts: list[StreamOutput] = []
    for a, b in itertools.pairwise([0, *cuts, len(block)]):
        r = front.stream(block.rows(a, b))
        assert front.last_tube is not None
        parts.append(back.process(*r, lower_a=front.last_tube[0], upper_a=front.last_tube[1]))
    np.testing.assert_array_equal(np.concatenate([p.contact for p in parts]), whole.contact)
    np.testing.assert_array_equal(
        np.concatenate([p.free_current_a for p in parts]), whole.free_current_a
    )


def test_online_decides_after_a_short_warm_up_and_exposes_the_tube() -> None:
    res = detect(REC, method="static", online=True)
    for mid in IDS:
        first = int(np.flatnonzero(res.contact[mid])[0])
        # 1 s of moving samples (and one spoke period) plus the detector's delay, not 5 s
        assert first < 300 + res.delay_samples
        lo, hi = res.traces[mid].static_lower_a, res.traces[mid].static_upper_a
        assert lo is not None
        assert hi is not None
        assert np.isnan(lo[0])
        assert np.all(np.isfinite(lo[-200:]))
        assert np.all(lo[-200:] < hi[-200:])
    off = detect(REC, method="calculated")
    assert off.traces[IDS[0]].static_lower_a is None
    static = detect(REC, method="static")
    assert static.traces[IDS[0]].static_upper_a is not None
