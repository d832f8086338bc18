"""Offline throughput of the whole pipeline against the thesis loop, in samples per second.

One sample is one time step of one motor (:data:`rimless.bench.SAMPLE_DEFINITION`). The
pipeline is what ``rimless detect`` does offline with a known calibration: read the canonical
HDF5 file, filter, model, detect and (thesis detectors) the short-contact filter. The loop is
``benchmarks/thesis_loop.py`` on the first part of the same recording, given the same
calibration; its per-sample rate is scaled to the pipeline's input (it is linear in length).
The speed-up is the ratio of the two rates, measured in the same run on the same machine.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from types import ModuleType
from typing import Any

from rimless.bench.loop import load_thesis_loop
from rimless.bench.report import Section
from rimless.bench.synthetic import synthetic_recording
from rimless.bench.targets import planned_target
from rimless.bench.timing import time_best
from rimless.detect import METHODS, Calibration, ThesisSettings, calibrate, detect, recording_head
from rimless.io import read_recording, write_recording
from rimless.params import Params, load_params
from rimless.recording import Recording

__all__ = [
    "FULL_LOOP_STEPS",
    "FULL_STEPS",
    "HEADLINE_METHOD",
    "QUICK_LOOP_STEPS",
    "QUICK_STEPS",
    "loop_inputs",
    "measure_throughput",
]

HEADLINE_METHOD = "calculated"
"""The detector of the headline figures: the thesis's Calculated-Detection, the algorithm the
loop transcribes, so the speed-up compares like with like."""

FULL_STEPS = 1_000_000
"""Time steps of the pipeline's input (x 6 motors), full run: 2.8 hours of rover time."""
QUICK_STEPS = 200_000
"""... ``--quick``."""
FULL_LOOP_STEPS = 6_000
"""Time steps the thesis loop is timed on (the first minute of the same input), full run."""
QUICK_LOOP_STEPS = 2_000
"""... ``--quick``."""

_CALIBRATION_S = 60.0  # the calibration is fitted on the first minute

# Detectors whose core loops over samples in Python: timed on a shorter input (quick, full),
# time steps; their cost per sample does not depend on the length.
_SLOW: dict[str, dict[bool, int]] = {"ours": {True: 20_000, False: 60_000}}


def loop_inputs(
    module: ModuleType, calibration: Calibration, source: str, settings: ThesisSettings
) -> tuple[dict[str, Any], Any]:
    """The loop's per-wheel calibration and settings equal to the pipeline's."""
    wheels = {}
    for motor_id, w in calibration.wheels.items():
        ref = calibration.angle_reference(motor_id, source)
        wheels[motor_id] = module.LoopWheel(
            gain=w.gain,
            offset_a=w.offset_a,
            coulomb_friction_nm=w.coulomb_friction_nm,
            viscous_friction_nm_s_per_rad=w.viscous_friction_nm_s_per_rad,
            angle_reference_rad=w.angle_reference_rad if ref is None else ref,
        )
    loop_settings = module.LoopSettings(
        window=settings.window,
        order=settings.order,
        horizon_samples=settings.horizon_samples,
        short_contact_samples=settings.contact_threshold_samples,
        verification_samples=settings.verification_samples,
    )
    return wheels, loop_settings


def _pipeline(
    path: Path, method: str, params: Params, calibration: Calibration
) -> Callable[[], int]:
    def run() -> int:
        recording = read_recording(path)
        result = detect(recording, method=method, params=params, calibration=calibration)
        return len(result.time_s)

    return run


def measure_throughput(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """Time the pipeline per detector and the thesis loop (module docstring)."""
    params = load_params()
    n_steps = QUICK_STEPS if quick else FULL_STEPS
    n_loop_steps = QUICK_LOOP_STEPS if quick else FULL_LOOP_STEPS
    repeat = 2 if quick else 3
    recording = synthetic_recording(n_samples=n_steps, params=params)
    motors = len(recording.motors)
    data: dict[str, Any] = {
        "detector": HEADLINE_METHOD,
        "input": "synthetic recording (rimless.bench.synthetic), canonical HDF5 on disk",
        "n_time_steps": n_steps,
        "n_motors": motors,
        "n_samples": n_steps * motors,
        "rover_time_s": n_steps / recording.sample_rate_hz,
    }
    per_detector: dict[str, dict[str, Any]] = {}
    with tempfile.TemporaryDirectory(prefix="rimless-bench-") as tmp:
        path = Path(tmp) / "throughput.h5"
        write_recording(path, recording)
        data["file_bytes"] = path.stat().st_size
        on_disk = read_recording(path)
        head = recording_head(on_disk, round(_CALIBRATION_S * on_disk.sample_rate_hz))
        timed_cal = time_best(lambda: calibrate([head], params=params), repeat=1)
        calibration = timed_cal.value.calibration
        data["calibration"] = {
            "samples_per_s": len(head) * motors / timed_cal.best_s,
            "best_s": timed_cal.best_s,
            "n_samples": len(head) * motors,
            "note": "calibrate() on the first minute, once, outside the timed pipeline; "
            "detect() without a calibration fits one on the whole recording",
        }
        for method in METHODS:
            steps = n_steps if method not in _SLOW else min(n_steps, _SLOW[method][quick])
            if steps < n_steps:
                short = Path(tmp) / f"throughput-{method}.h5"
                write_recording(short, recording_head(recording, steps))
                source, runs = short, 1
            else:
                source, runs = path, repeat
            progress(f"throughput: pipeline, {method}, {steps * motors:,} samples")
            timed = time_best(_pipeline(source, method, params, calibration), repeat=runs)
            per_detector[method] = {
                "samples_per_s": steps * motors / timed.best_s,
                "best_s": timed.best_s,
                "median_s": timed.median_s,
                "runs": timed.runs,
                "n_samples": steps * motors,
            }
        loop = _time_loop(on_disk, n_loop_steps, calibration, params, repeat, progress)
    data["per_detector"] = per_detector
    headline = per_detector[HEADLINE_METHOD]["samples_per_s"]
    data["samples_per_s"] = headline
    note = ""
    if loop is None:
        data["speedup_vs_loop"] = None
        note = "benchmarks/thesis_loop.py not found (not a source checkout)"
        data["loop"] = {"status": f"not measured: {note}"}
    else:
        data["loop"] = loop
        data["speedup_vs_loop"] = headline / loop["samples_per_s"]
        for row in per_detector.values():
            row["speedup_vs_loop"] = row["samples_per_s"] / loop["samples_per_s"]
    targets = (
        planned_target("throughput.samples_per_s", headline),
        planned_target("throughput.speedup_vs_loop", data["speedup_vs_loop"], note=note),
    )
    return Section(name="throughput", status="measured", data=data, targets=targets)


def _time_loop(
    recording: Recording,
    n_steps: int,
    calibration: Calibration,
    params: Params,
    repeat: int,
    progress: Callable[[str], None],
) -> Mapping[str, Any] | None:
    module = load_thesis_loop()
    if module is None:
        return None
    head = recording_head(recording, n_steps)
    wheels, settings = loop_inputs(module, calibration, recording.source, ThesisSettings())
    samples = len(head) * len(head.motors)
    progress(f"throughput: thesis loop, {samples:,} samples")
    timed = time_best(
        lambda: module.thesis_loop(head, wheels=wheels, params=params, settings=settings),
        repeat=repeat,
    )
    return {
        "samples_per_s": samples / timed.best_s,
        "best_s": timed.best_s,
        "median_s": timed.median_s,
        "runs": timed.runs,
        "n_samples": samples,
        "path": "benchmarks/thesis_loop.py",
        "note": "timed on a shorter input than the pipeline; its cost is linear per sample",
    }
