"""The in-place forms of the thesis pipeline equal the plain ones bit for bit: the column
model, the offline front end that evaluates it block by block, and the delay line."""

from __future__ import annotations

import itertools
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rimless.detect import DelayLine, ThesisSettings, WheelCalibration, detect, stream_input
from rimless.detect.calibration import calibrated_currents_columns
from rimless.detect.modelterms import ColumnModel
from rimless.detect.synthetic import synthetic_recording
from rimless.detect.thesis import ThesisFrontEnd
from rimless.io import read_recording, write_recording
from rimless.params import load_params
from rimless.signal import savgol_smooth_many

PARAMS = load_params(None)
REC = synthetic_recording(gait="sync", duration_s=6.0, seed=7, gain=0.1, noise_fraction=0.05)
IDS = REC.motor_ids
WHEELS = [
    WheelCalibration(
        gain=0.1 + 0.01 * j,
        offset_a=0.02 * j - 0.03,
        coulomb_friction_nm=0.01 * j,
        viscous_friction_nm_s_per_rad=0.001 * (j % 3),
    )
    for j in range(len(IDS))
]


def _column_model(block_rows: int) -> ColumnModel:
    d = PARAMS.drive
    k_t, iota = d.torque_constant_nm_per_a, d.gear_ratio
    return ColumnModel(
        PARAMS,
        IDS,
        gain=[w.gain for w in WHEELS],
        offset_a=[w.offset_a for w in WHEELS],
        coulomb_a=[w.gain * w.coulomb_friction_nm / k_t for w in WHEELS],
        viscous_a_s_per_rad=[w.gain * w.viscous_friction_nm_s_per_rad * iota / k_t for w in WHEELS],
        block_rows=block_rows,
    )


def _inputs() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(11)
    n = 3001
    phi = np.cumsum(rng.normal(0.02, 0.05, (n, len(IDS))), axis=0) - 40.0
    w = rng.normal(0.0, 2.0, (n, len(IDS)))
    w[::97] = 0.0  # standstill: sign(0) and tanh(0)
    w[5::89] = 1e-4  # inside the smooth sign's ramp
    a = rng.normal(0.0, 5.0, (n, len(IDS)))
    a[::13] = 0.0  # zero torque at the wheel (signed zeros through the gearbox)
    a[7::101] = -0.0
    phi[3::50] = -0.0
    return phi, w, a


@pytest.mark.parametrize("block_rows", [1, 7, 512, 4096])
def test_column_model_equals_calibrated_currents_columns(block_rows: int) -> None:
    phi, w, a = _inputs()
    refs = np.linspace(-3.0, 3.0, len(IDS))
    want_f, want_c = calibrated_currents_columns(
        PARAMS, IDS, WHEELS, angle_rad=phi + refs, velocity_rad_s=w, acceleration_rad_s2=a
    )
    free, contact = np.empty_like(w), np.empty_like(w)
    model = _column_model(block_rows)
    model.evaluate(phi, w, a, free_out=free, contact_out=contact, angle_offset_rad=refs)
    np.testing.assert_array_equal(free, want_f)
    np.testing.assert_array_equal(contact, want_c)
    # the angle as given (no offset), strided inputs, a second call on the same buffers
    phi2 = np.asfortranarray(phi + refs)
    model.evaluate(phi2, w, a, free_out=free, contact_out=contact)
    np.testing.assert_array_equal(free, want_f)
    np.testing.assert_array_equal(contact, want_c)


def test_column_model_checks_shapes() -> None:
    phi, w, a = _inputs()
    out = np.empty_like(w)
    with pytest.raises(ValueError, match="free_out"):
        _column_model(64).evaluate(phi, w, a, free_out=out[:-1], contact_out=out)
    with pytest.raises(ValueError, match="gain"):
        ColumnModel(PARAMS, IDS, gain=[1.0], offset_a=0, coulomb_a=0, viscous_a_s_per_rad=0)


@pytest.mark.parametrize("variant", ["physical", "thesis"])
def test_offline_front_end_equals_filters_then_model(variant: str) -> None:
    block = stream_input(REC)
    refs = np.linspace(0.1, 0.6, len(IDS))
    s = ThesisSettings()
    front = ThesisFrontEnd(
        PARAMS, IDS, WHEELS, refs, settings=s, variant=variant, delta_s=1.0 / REC.sample_rate_hz
    )
    cur, free, contact, en = front.offline(block)
    (want_cur,) = savgol_smooth_many(block.current_a, derivs=(0,), delta_s=front.delta_s)
    vel, acc = savgol_smooth_many(block.velocity_rad_s, derivs=(0, 1), delta_s=front.delta_s)
    want_f, want_c = calibrated_currents_columns(
        PARAMS,
        IDS,
        WHEELS,
        angle_rad=block.position_rad + refs,
        velocity_rad_s=vel,
        acceleration_rad_s2=acc,
        variant=variant,
    )
    np.testing.assert_array_equal(cur, want_cur)
    np.testing.assert_array_equal(free, want_f)
    np.testing.assert_array_equal(contact, want_c)
    np.testing.assert_array_equal(en, block.enabled)
    f2, c2 = front.model(block.position_rad, vel, acc)
    np.testing.assert_array_equal(f2, want_f)
    np.testing.assert_array_equal(c2, want_c)


def _delay_reference(parts: list[np.ndarray], delay: int) -> list[np.ndarray]:
    buf: np.ndarray | None = None
    out = []
    for x in parts:
        if buf is None:
            if x.shape[0] == 0:
                out.append(x.copy())
                continue
            buf = np.repeat(x[:1], delay, axis=0)
        ext = np.concatenate([buf, x])
        out.append(ext[: x.shape[0]])
        buf = ext[x.shape[0] :]
    return out


@pytest.mark.parametrize("delay", [0, 1, 5, 25])
def test_delay_line_equals_concatenate_and_cut(delay: int) -> None:
    x = np.random.default_rng(delay).standard_normal((200, 3))
    cuts = [0, 0, 3, 4, 30, 31, 90, 200]
    parts = [x[a:b] for a, b in itertools.pairwise(cuts)]
    line = DelayLine(delay)
    got = [line.process(p) for p in parts]
    for g, w in zip(got, _delay_reference(parts, delay), strict=True):
        np.testing.assert_array_equal(g, w)
    np.testing.assert_array_equal(line.flush(), x[200 - delay :])


def test_stream_input_views_a_read_recording_and_detect_agrees(tmp_path: Path) -> None:
    path = tmp_path / "rec.h5"
    write_recording(path, REC)
    read = read_recording(path)
    block = stream_input(read)
    for name in ("current_a", "position_rad", "velocity_rad_s"):
        arr = getattr(block, name)
        want = np.column_stack([getattr(read.motors[i], name) for i in IDS])
        np.testing.assert_array_equal(arr, want)
        assert not arr.flags.writeable  # a view of the recording's traces, not a copy
        assert np.shares_memory(arr, getattr(read.motors[IDS[0]], name))
    # a recording whose traces are separate arrays: copies, and the same decisions
    copied = replace(
        read,
        motors={
            k: replace(v, current_a=v.current_a.copy(), velocity_rad_s=v.velocity_rad_s.copy())
            for k, v in read.motors.items()
        },
    )
    assert stream_input(copied).current_a.flags.writeable
    for method in ("static", "calculated"):
        a = detect(read, method=method, params=PARAMS)
        b = detect(copied, method=method, params=PARAMS)
        for i in IDS:
            np.testing.assert_array_equal(a.contact[i], b.contact[i])
            np.testing.assert_array_equal(
                a.traces[i].contact_current_a, b.traces[i].contact_current_a
            )
