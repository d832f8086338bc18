"""Scaling: time and peak memory of the chunked pipeline from 1 minute to 10 hours of rover time.

Synthetic recordings (:mod:`rimless.bench.synthetic`, not the simulator) are written into a
temporary directory as canonical HDF5 files (the layout and compression
:func:`rimless.io.write_recording` uses), chunk by chunk, so even 10 hours never sit in memory.
Each file is then processed in a fresh interpreter (:mod:`rimless.bench._scaling_worker`): it
warms up on a small file, calibrates on the first minute, notes its peak resident set, then
streams the file through :func:`rimless.io.iter_chunks` (:data:`CHUNK_SAMPLES` per read) and
the Calculated-Detection's streaming cores (front end, decision core, short-contact filter),
fed :data:`~rimless.bench._scaling_worker.FEED_ROWS` rows at a time, counting the decisions as
they are published, and reports the time and the growth of its peak resident set. Targets: time
linear in length (the exponent of a power-law fit of time against length at most 1.1) and peak
memory at most three times the input file's size.
"""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from rimless.bench._scaling_worker import FEED_ROWS
from rimless.bench.memory import run_isolated
from rimless.bench.report import Section
from rimless.bench.synthetic import synthetic_recording
from rimless.bench.targets import planned_target
from rimless.errors import OutputExistsError
from rimless.io.hdf5 import dataset_options
from rimless.io.layout import DEFAULT_COMPRESSION

__all__ = [
    "CHUNK_SAMPLES",
    "FEED_ROWS",
    "FULL_LENGTHS_S",
    "QUICK_LENGTHS_S",
    "measure_scaling",
    "time_exponent",
    "write_synthetic_hdf5",
]

FULL_LENGTHS_S = (60.0, 600.0, 3600.0, 36000.0)
"""Rover time of the scaling rows, s: 1 min, 10 min, 1 h, 10 h."""
QUICK_LENGTHS_S = (60.0, 600.0, 3600.0)
"""``--quick``: up to one hour."""
CHUNK_SAMPLES = 12_000
"""Time steps per chunk the pipeline reads (2 minutes at 100 Hz, ~1.9 MiB for six motors;
longer chunks gain no speed). The cores work on :data:`FEED_ROWS` of it at a time."""

_WRITE_CHUNK = 360_000  # time steps generated and written at once (one hour)
_RATE_HZ = 100.0


def _dataset(group: h5py.Group, name: str, n: int, dtype: Any, units: str) -> h5py.Dataset:
    ds = group.create_dataset(
        name, shape=(n,), dtype=dtype, **dataset_options(DEFAULT_COMPRESSION, n)
    )
    ds.attrs["units"] = units
    return ds


def write_synthetic_hdf5(
    path: Path, *, n_samples: int, seed: int = 0, write_chunk: int = _WRITE_CHUNK
) -> int:
    """Write ``n_samples`` time steps of the synthetic recording as a canonical HDF5 file.

    Generated and written ``write_chunk`` steps at a time; returns the file's size, bytes.
    The file is written to a temporary name and renamed; an existing ``path`` is refused.
    """
    if path.exists():
        raise OutputExistsError(f"{path}: exists")
    tmp = path.with_name(f".{path.name}.tmp")
    first = synthetic_recording(n_samples=1, seed=seed)
    try:
        with h5py.File(tmp, "w") as f:
            f.attrs["format"] = "rimless-recording"
            f.attrs["format_version"] = 1
            f.attrs["sample_rate_hz"] = first.sample_rate_hz
            f.attrs["generator"] = "rimless.bench.synthetic"
            time_ds = _dataset(f, "time", n_samples, np.float64, "s")
            columns: dict[str, dict[str, h5py.Dataset]] = {}
            motors = f.create_group("motors")
            for motor_id in first.motor_ids:
                g = motors.create_group(motor_id)
                columns[motor_id] = {
                    "current": _dataset(g, "current", n_samples, np.float64, "A"),
                    "position": _dataset(g, "position", n_samples, np.float64, "rad"),
                    "velocity": _dataset(g, "velocity", n_samples, np.float64, "rad/s"),
                    "enabled": _dataset(g, "enabled", n_samples, np.uint8, "1"),
                }
            for start in range(0, n_samples, write_chunk):
                stop = min(start + write_chunk, n_samples)
                rec = synthetic_recording(n_samples=stop - start, start_sample=start, seed=seed)
                time_ds[start:stop] = rec.time_s
                for motor_id, trace in rec.motors.items():
                    cols = columns[motor_id]
                    cols["current"][start:stop] = trace.current_a
                    cols["position"][start:stop] = trace.position_rad
                    cols["velocity"][start:stop] = trace.velocity_rad_s
                    assert trace.enabled is not None
                    cols["enabled"][start:stop] = trace.enabled.astype(np.uint8)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path.stat().st_size


def time_exponent(n_samples: list[float], elapsed_s: list[float]) -> float | None:
    """Exponent b of the least-squares fit ``time = a n^b`` (1: linear), or None (< 2 rows)."""
    if len(n_samples) < 2:
        return None
    x = np.log(np.asarray(n_samples, dtype=np.float64))
    y = np.log(np.asarray(elapsed_s, dtype=np.float64))
    slope, _ = np.polyfit(x, y, 1)
    return float(slope)


def _label(seconds: float) -> str:
    if seconds >= 3600:
        return f"{seconds / 3600:g} h"
    if seconds >= 60:
        return f"{seconds / 60:g} min"
    return f"{seconds:g} s"


def measure_scaling(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """Write the files, process each in a fresh process, fit the exponent (module docstring)."""
    lengths = QUICK_LENGTHS_S if quick else FULL_LENGTHS_S
    rows: list[dict[str, Any]] = []
    with tempfile.TemporaryDirectory(prefix="rimless-bench-scaling-") as tmp:
        warmup = Path(tmp) / "warmup.h5"
        # two chunks: the warm-up reaches the steady state of a chunk's buffers
        write_synthetic_hdf5(warmup, n_samples=2 * CHUNK_SAMPLES, seed=99)
        for seconds in lengths:
            n = round(seconds * _RATE_HZ)
            path = Path(tmp) / f"scaling-{n}.h5"
            progress(f"scaling: writing {_label(seconds)} ({n:,} time steps)")
            size = write_synthetic_hdf5(path, n_samples=n)
            progress(f"scaling: processing {_label(seconds)} in a fresh process")
            result = run_isolated(
                "rimless.bench._scaling_worker",
                [str(path), "--warmup", str(warmup), "--chunk-samples", str(CHUNK_SAMPLES)],
            )
            samples = int(result["n_samples"])
            growth = int(result["peak_rss_growth_bytes"])
            alloc = int(result["peak_alloc_bytes"])
            rows.append(
                {
                    "label": _label(seconds),
                    "rover_time_s": seconds,
                    "n_time_steps": n,
                    "n_samples": samples,
                    "file_bytes": size,
                    "raw_bytes": int(result["raw_bytes"]),
                    "mode": f"chunks of {CHUNK_SAMPLES:,}, fed {FEED_ROWS:,} rows at a time",
                    "elapsed_s": float(result["elapsed_s"]),
                    "samples_per_s": samples / float(result["elapsed_s"]),
                    "peak_rss_growth_bytes": growth,
                    "peak_alloc_bytes": alloc,
                    "baseline_rss_bytes": int(result["baseline_rss_bytes"]),
                    "memory_ratio": alloc / size,
                    "rss_ratio": growth / size,
                    "peak_reset": bool(result["peak_reset"]),
                    "contact_fraction": float(result["contact_fraction"]),
                }
            )
            path.unlink()
    exponent = time_exponent([r["n_samples"] for r in rows], [r["elapsed_s"] for r in rows])
    worst = max((r["memory_ratio"] for r in rows), default=math.nan)
    data: dict[str, Any] = {
        "detector": "calculated (streaming cores)",
        "input": f"synthetic canonical HDF5 (compression {DEFAULT_COMPRESSION!r}, as "
        "rimless.io writes)",
        "chunk_samples": CHUNK_SAMPLES,
        "feed_rows": FEED_ROWS,
        "rows": rows,
        "time_exponent": exponent,
        "memory_ratio_max": worst,
        "memory_definition": "peak of the memory the pipeline allocates during the run (every "
        "Python and numpy allocation, tracemalloc, in a second untimed pass after imports, a "
        "warm-up run and the calibration), divided by the input file's size on disk; "
        "rss_ratio: growth of the worker's peak RSS over its RSS before the run, for reference "
        "(it depends on whether the allocator reuses freed pages: 0-4 MiB on a 1 MiB file)",
    }
    targets = (
        planned_target("scaling.time_exponent", exponent),
        planned_target("scaling.memory_ratio_max", worst),
    )
    return Section(name="scaling", status="measured", data=data, targets=targets)
