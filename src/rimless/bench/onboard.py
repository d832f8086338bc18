"""Onboard: compute time of the streaming detector per 100 Hz tick, six motors at once.

An onboard node receives one sample of every motor per tick (10 ms at 100 Hz) and must publish
its decisions within the tick. This section feeds a recording to the streaming core one tick
at a time, as the node would, and times each ``process`` call with
:func:`time.perf_counter_ns`. The first ticks (before the detector is warmed up) are timed too.
Each detector makes :data:`PASSES` passes over the recording, each with a fresh core, and the
figures are those of the pass with the least median tick, as the offline pipeline's are its
best of three repeats: on a shared machine the same code's median moves by half within minutes
(the README's timings), and a node on the rover has its CPU to itself. Every pass's median is
reported beside it.
DDS (ROS 2 middleware) latency needs an onboard node, which does not exist yet.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rimless.bench.report import Section
from rimless.bench.targets import planned_target
from rimless.bench.timing import tick_stats
from rimless.detect import (
    ONLINE_CALIBRATION_S,
    OursCore,
    StreamInput,
    ThesisBackEnd,
    ThesisSettings,
    calibrate,
    recording_head,
    stream_input,
    thesis_front_end,
)
from rimless.params import Params, load_params
from rimless.recording import Recording

__all__ = ["BUDGET_US", "HEADLINE_METHOD", "PASSES", "measure_onboard", "tick_durations_ns"]

BUDGET_US = 10_000.0
"""One tick at 100 Hz, microseconds."""

PASSES = 3
"""Passes over the recording per detector (module docstring: the least median's pass counts)."""

HEADLINE_METHOD = "ours"
"""The detector the onboard target applies to: the default (``rimless detect``'s)."""

DDS_STATUS = "not measured: no onboard node yet"


def _ours(params: Params, recording: Recording) -> Callable[[StreamInput], Any]:
    core = OursCore(params, recording.motor_ids, delta_s=1.0 / recording.sample_rate_hz)
    return core.process


def _calculated(params: Params, recording: Recording) -> Callable[[StreamInput], Any]:
    ids = recording.motor_ids
    warm = recording_head(recording, round(ONLINE_CALIBRATION_S * recording.sample_rate_hz))
    calibration = calibrate([warm], params=params).calibration
    settings = ThesisSettings()
    front = thesis_front_end(
        params,
        ids,
        calibration,
        recording.source,
        sample_rate_hz=recording.sample_rate_hz,
        settings=settings,
    )
    zeros = np.zeros(len(ids))
    back = ThesisBackEnd("calculated", settings, bounds=(zeros, zeros))

    def tick(block: StreamInput) -> Any:
        return back.process(*front.stream(block))

    return tick


_FACTORIES = {"ours": _ours, "calculated": _calculated}


def tick_durations_ns(
    process: Callable[[StreamInput], Any], block: StreamInput, *, ticks: int
) -> np.ndarray:
    """Feed ``block`` one row per call; the duration of each call, ns."""
    out = np.empty(ticks, dtype=np.int64)
    clock = time.perf_counter_ns
    for k in range(ticks):
        row = block.rows(k, k + 1)
        start = clock()
        process(row)
        out[k] = clock() - start
    return out


def measure_onboard(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """Per-tick compute time of the streaming detectors on a simulated rover recording."""
    from rimless.sim import simulate

    params = load_params()
    duration_s = 20.0 if quick else 60.0
    recording = simulate("rover-tripod", duration_s=duration_s, seed=11, params=params)
    block = stream_input(recording)
    ticks = len(recording)
    detectors: dict[str, Any] = {}
    for name, factory in _FACTORIES.items():
        progress(
            f"onboard: {name}, {PASSES} passes of {ticks} ticks of {len(recording.motors)} motors"
        )
        passes = [
            tick_stats(tick_durations_ns(factory(params, recording), block, ticks=ticks))
            for _ in range(PASSES)
        ]
        best = min(passes, key=lambda stats: stats.median_us)
        detectors[name] = best.to_dict() | {"pass_medians_us": [p.median_us for p in passes]}
    head = detectors[HEADLINE_METHOD]
    data: dict[str, Any] = {
        "detector": HEADLINE_METHOD,
        "motors": len(recording.motors),
        "input": f"simulate('rover-tripod', duration_s={duration_s:g}, seed=11)",
        "tick": head,
        "per_detector": detectors,
        "budget_us": BUDGET_US,
        "dds_latency": DDS_STATUS,
    }
    targets = (
        planned_target("onboard.tick_median_us", head["median_us"]),
        planned_target("onboard.tick_p99_us", head["p99_us"]),
    )
    return Section(name="onboard", status="measured", data=data, targets=targets)
