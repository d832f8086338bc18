"""Simulator real-time factor: rover time simulated per second of wall time, whole rover.

``rimless.sim.simulate`` of a whole-rover case (all six wheels, tripod gait on flat ground),
timed end to end (model build, settling, stepping, sensor model): real-time factor = simulated
duration / wall time. Target: 50x (a 60 s recording in 1.2 s).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rimless.bench.report import Section
from rimless.bench.targets import planned_target
from rimless.bench.timing import time_best

__all__ = ["CASE", "measure_simulator"]

CASE = "rover-tripod"
"""The whole-rover case that is timed."""


def measure_simulator(*, quick: bool, progress: Callable[[str], None]) -> Section:
    """Time one whole-rover simulation (module docstring)."""
    from rimless.sim import simulate

    duration_s = 20.0 if quick else 60.0
    progress(f"simulator: {CASE}, {duration_s:g} s of rover time")
    timed = time_best(
        lambda: simulate(CASE, duration_s=duration_s, seed=5), repeat=1 if quick else 2
    )
    rtf = duration_s / timed.best_s
    data: dict[str, Any] = {
        "case": CASE,
        "duration_s": duration_s,
        "wall_s": timed.best_s,
        "runs": timed.runs,
        "motors": len(timed.value.motors),
        "real_time_factor": rtf,
    }
    return Section(
        name="simulator",
        status="measured",
        data=data,
        targets=(planned_target("simulator.real_time_factor", rtf),),
    )
