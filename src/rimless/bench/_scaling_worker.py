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
from rimless.io import iter_chunks
from rimless.params import Params, load_params
from rimless.recording import Recording

__all__ = ["calibrate_head", "main", "process_file"]

_CALIBRATION_SAMPLES = 6_000  # the first minute at 100 Hz


def calibrate_head(path: Path, *, params: Params) -> tuple[Calibration, Recording]:
    """The calibration fitted on the first minute of the file, and that minute."""
    head = next(iter(iter_chunks(path, chunk_samples=_CALIBRATION_SAMPLES)))
    return calibrate([head], params=params).calibration, head


def process_file(
    path: Path, *, chunk_samples: int, params: Params, calibration: Calibration, head: Recording
) -> tuple[int, int, float]:
    """Stream every chunk of the file through the Calculated-Detection's streaming cores.

    Returns (time steps, motors, fraction of contact decisions).
    """
    ids = head.motor_ids
    settings = ThesisSettings()
    front = thesis_front_end(
        params, ids, calibration, head.source, sample_rate_hz=head.sample_rate_hz, settings=settings
    )
    zeros = np.zeros(len(ids))
    back = ThesisBackEnd("calculated", settings, bounds=(zeros, zeros))
    decisions: list[np.ndarray] = []
    steps = 0
    for chunk in iter_chunks(path, chunk_samples=chunk_samples):
        out = back.process(*front.stream(stream_input(chunk)))
        decisions.append(out.contact)
        steps += len(chunk)
    decisions.append(back.flush().contact)
    contact = np.concatenate(decisions)
    return steps, len(ids), float(contact.mean()) if contact.size else 0.0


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
