"""The scaling worker's pipeline: the same decisions however the chunks are fed."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rimless.bench._scaling_worker import calibrate_head, process_file
from rimless.bench.scaling import write_synthetic_hdf5
from rimless.detect import detect
from rimless.io import read_recording
from rimless.params import load_params


def test_feed_rows_and_chunks_do_not_change_the_decisions(tmp_path: Path) -> None:
    path = tmp_path / "s.h5"
    write_synthetic_hdf5(path, n_samples=2_500)
    params = load_params()
    cal, head = calibrate_head(path, params=params)
    results = {
        (chunk, feed): process_file(
            path, chunk_samples=chunk, params=params, calibration=cal, head=head, feed_rows=feed
        )
        for chunk, feed in [(2_500, 2_500), (1_000, 333), (700, 1_000), (2_500, 1)]
    }
    assert len(set(results.values())) == 1
    steps, motors, fraction = next(iter(results.values()))
    assert (steps, motors) == (2_500, 6)
    # the streaming decisions, published late, over the offline ones (the same cores)
    offline = detect(read_recording(path), method="calculated", params=params, calibration=cal)
    contacts = sum(int(np.count_nonzero(c)) for c in offline.contact.values())
    assert 0.0 < fraction < 1.0
    assert abs(fraction * steps * motors - contacts) <= 0.05 * contacts
