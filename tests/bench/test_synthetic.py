"""Synthetic recordings and the cheap canonical HDF5 writer of the scaling benchmark."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rimless.bench.scaling import time_exponent, write_synthetic_hdf5
from rimless.bench.synthetic import synthetic_recording
from rimless.errors import OutputExistsError
from rimless.io import iter_chunks, read_recording


def test_adjacent_ranges_continue_each_other() -> None:
    whole = synthetic_recording(n_samples=300)
    second = synthetic_recording(n_samples=100, start_sample=200)
    np.testing.assert_allclose(second.time_s, whole.time_s[200:])
    for motor_id, trace in whole.motors.items():
        np.testing.assert_allclose(second.motors[motor_id].position_rad, trace.position_rad[200:])
        np.testing.assert_allclose(
            second.motors[motor_id].velocity_rad_s, trace.velocity_rad_s[200:]
        )


def test_written_file_reads_back_as_the_recording(tmp_path: Path) -> None:
    path = tmp_path / "s.h5"
    size = write_synthetic_hdf5(path, n_samples=2500, write_chunk=1000)
    assert size == path.stat().st_size > 0
    got = read_recording(path)
    assert len(got) == 2500
    assert got.motor_ids == ("01", "02", "03", "04", "05", "06")
    parts = [synthetic_recording(n_samples=1000, start_sample=s) for s in (0, 1000)]
    parts.append(synthetic_recording(n_samples=500, start_sample=2000))
    want = np.concatenate([p.motors["03"].current_a for p in parts])
    np.testing.assert_array_equal(got.motors["03"].current_a, want)
    chunks = list(iter_chunks(path, chunk_samples=700))
    assert sum(len(c) for c in chunks) == 2500
    with pytest.raises(OutputExistsError):
        write_synthetic_hdf5(path, n_samples=10)


def test_time_exponent() -> None:
    n = [1e3, 1e4, 1e5]
    assert time_exponent(n, [1e-3 * x for x in n]) == pytest.approx(1.0)
    assert time_exponent(n, [1e-9 * x**2 for x in n]) == pytest.approx(2.0)
    assert time_exponent([1.0], [1.0]) is None
