"""Worker of the scaling benchmark: one file through the chunked pipeline, in a fresh process.

``python -m rimless.bench._scaling_worker FILE --warmup SMALL --chunk-samples N`` prints one
JSON line: time, samples, peak-RSS growth. See :mod:`rimless.bench.scaling`.
"""

from __future__ import annotations

import argparse
import gc
import json
import time
import tracemalloc
from pathlib import Path

import numpy as np

from rimless.bench.memory import current_rss_bytes, peak_rss_bytes, reset_peak_rss
from rimless.detect import (
    Calibration,
    ThesisBackEnd,
    ThesisSettings,
    calibrate,
    stream_input,
    thesis_front_end,
)
from rimless.io import iter_chunks, slice_recording
from rimless.params import Params, load_params
from rimless.recording import Recording

__all__ = ["FEED_ROWS", "calibrate_head", "main", "process_file"]

_CALIBRATION_SAMPLES = 6_000  # the first minute at 100 Hz
FEED_ROWS = 1_000
"""Rows fed to the streaming cores at once (10 s at 100 Hz): their working arrays, about
0.8 MiB for six motors, stay near a one-minute file's size. Feeding whole 12 000-row chunks is
about 30 % faster per sample (fewer calls), at about 16 of its arrays (9 MiB) held at once."""


def calibrate_head(path: Path, *, params: Params) -> tuple[Calibration, Recording]:
    """The calibration fitted on the first minute of the file, and that minute."""
    head = next(iter(iter_chunks(path, chunk_samples=_CALIBRATION_SAMPLES)))
    return calibrate([head], params=params).calibration, head


def process_file(
    path: Path,
    *,
    chunk_samples: int,
    params: Params,
    calibration: Calibration,
    head: Recording,
    feed_rows: int = FEED_ROWS,
) -> tuple[int, int, float]:
    """Stream every chunk of the file through the Calculated-Detection's streaming cores.

    Each chunk read is fed to the cores ``feed_rows`` rows at a time (the cores give the same
    decisions for any cut of the stream), so their working arrays are ``feed_rows`` long
    whatever the chunk. Returns (time steps, motors, fraction of contact decisions).
    """
    ids = head.motor_ids
    settings = ThesisSettings()
    front = thesis_front_end(
        params, ids, calibration, head.source, sample_rate_hz=head.sample_rate_hz, settings=settings
    )
    zeros = np.zeros(len(ids))
    back = ThesisBackEnd("calculated", settings, bounds=(zeros, zeros))
    contacts = decided = 0  # decisions are counted as they are published, not kept
    steps = 0
    for chunk in iter_chunks(path, chunk_samples=chunk_samples):
        for start in range(0, len(chunk), feed_rows):
            rows = stream_input(slice_recording(chunk, start, start + feed_rows))
            out = back.process(*front.stream(rows))
            contacts += int(np.count_nonzero(out.contact))
            decided += out.contact.size
            steps += len(rows)
    tail = back.flush().contact
    contacts += int(np.count_nonzero(tail))
    decided += tail.size
    return steps, len(ids), contacts / decided if decided else 0.0


def main() -> None:
    """Warm up, measure one file, print the JSON line."""
    parser = argparse.ArgumentParser()
    parser.add_argument("path", type=Path)
    parser.add_argument("--warmup", type=Path, required=True)
    parser.add_argument("--chunk-samples", type=int, required=True)
    args = parser.parse_args()
    params = load_params()
    cal, head = calibrate_head(args.warmup, params=params)
    process_file(
        args.warmup, chunk_samples=args.chunk_samples, params=params, calibration=cal, head=head
    )
    cal, head = calibrate_head(args.path, params=params)
    gc.collect()
    reset = reset_peak_rss()
    baseline = current_rss_bytes() if reset else peak_rss_bytes()
    start = time.perf_counter()
    steps, motors, fraction = process_file(
        args.path, chunk_samples=args.chunk_samples, params=params, calibration=cal, head=head
    )
    elapsed = time.perf_counter() - start
    growth = max(peak_rss_bytes() - baseline, 0)
    # the same run again, untimed, with every allocation traced (numpy's included): the peak of
    # what the pipeline holds at once, free of the allocator's page reuse that makes RSS
    # growth jump between 0 and a few MiB for a small file
    gc.collect()
    tracemalloc.start()
    process_file(
        args.path, chunk_samples=args.chunk_samples, params=params, calibration=cal, head=head
    )
    alloc_peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    raw = steps * (8 + motors * (3 * 8 + 1))
    print(
        json.dumps(
            {
                "n_time_steps": steps,
                "n_samples": steps * motors,
                "elapsed_s": elapsed,
                "baseline_rss_bytes": baseline,
                "peak_reset": reset,
                "peak_rss_growth_bytes": growth,
                "peak_alloc_bytes": alloc_peak,
                "raw_bytes": raw,
                "contact_fraction": fraction,
            }
        )
    )


if __name__ == "__main__":
    main()
