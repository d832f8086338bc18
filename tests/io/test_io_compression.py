"""HDF5 compression choices: every one reads back the same samples; bad choices are refused."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

from rimless.errors import RecordingError
from rimless.io import iter_chunks, read_recording, write_recording
from rimless.io.layout import COMPRESSIONS, DEFAULT_COMPRESSION


@pytest.mark.parametrize("compression", COMPRESSIONS)
def test_every_compression_round_trips(
    tmp_path: Path, make_recording: Any, same_recording: Any, compression: str
) -> None:
    rec = make_recording(300)
    path = tmp_path / "r.h5"
    write_recording(path, rec, compression=compression)
    same_recording(read_recording(path), rec)
    chunks = list(iter_chunks(path, chunk_samples=70))
    np.testing.assert_array_equal(
        np.concatenate([c.motors["04"].current_a for c in chunks]), rec.motors["04"].current_a
    )
    with h5py.File(path, "r") as f:
        ds = f["motors/01/current"]
        assert ds.compression == (None if compression == "none" else compression)
        assert (ds.chunks is None) == (compression == "none")  # none: contiguous


def test_default_is_contiguous_and_uncompressed(tmp_path: Path, make_recording: Any) -> None:
    assert DEFAULT_COMPRESSION == "none"
    write_recording(tmp_path / "r.h5", make_recording(50))
    with h5py.File(tmp_path / "r.h5", "r") as f:
        assert f["motors/02/velocity"].compression is None
        assert f["motors/02/velocity"].chunks is None


def test_unknown_compression_is_refused_before_writing(tmp_path: Path, make_recording: Any) -> None:
    with pytest.raises(RecordingError, match="compression"):
        write_recording(tmp_path / "r.h5", make_recording(10), compression="zstd")
    assert not (tmp_path / "r.h5").exists()
