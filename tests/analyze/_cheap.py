"""Cheap canonical recordings for the campaign tests (built directly, no simulator)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rimless.io import write_recording
from rimless.recording import MotorTrace, Recording


def cheap_recording(
    n: int = 200, *, motors: tuple[str, ...] = ("01",), seed: int = 0, truth: bool = True
) -> Recording:
    """A wheel turning at 2 rad/s with a current that rises over each spoke's first half."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=np.float64) / 100.0
    pos = np.asarray(2.0 * t + rng.uniform(0, 2), dtype=np.float64)
    traces = {}
    gt = {}
    for m in motors:
        contact = (np.sin(3 * pos) > 0).astype(np.uint8)
        current = 0.05 + 0.3 * contact * np.sin(3 * pos) + 0.01 * rng.standard_normal(n)
        traces[m] = MotorTrace(current_a=current, position_rad=pos, velocity_rad_s=np.full(n, 2.0))
        gt[m] = contact
    return Recording(
        time_s=t,
        sample_rate_hz=100.0,
        motors=traces,
        ground_truth_contact=gt if truth else {},
        source="cheap",
    )


@pytest.fixture
def make_recordings(tmp_path: Path) -> Callable[..., list[Path]]:
    def make(count: int, *, folder: str = "recs", **kwargs: object) -> list[Path]:
        d = tmp_path / folder
        d.mkdir(exist_ok=True)
        paths = []
        for k in range(count):
            p = d / f"run_{k:04d}.h5"
            write_recording(p, cheap_recording(seed=k, **kwargs))  # type: ignore[arg-type]
            paths.append(p)
        return paths

    return make
