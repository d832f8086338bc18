"""Wall-clock timing helpers: best-of-n runs of a call, and statistics of many short ticks.

All times come from :func:`time.perf_counter` (or its nanosecond form), a monotonic clock of the
highest resolution the platform has. Benchmarks report these figures; nothing fails on them.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Generic, TypeVar

import numpy as np

__all__ = ["TickStats", "Timed", "tick_stats", "time_best"]

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Timed(Generic[T]):
    """The result of :func:`time_best`.

    Attributes:
        value: what the last call returned.
        best_s: the shortest of the timed calls, s (the least disturbed by other processes).
        median_s: their median, s.
        runs: how many calls were timed.
    """

    value: T
    best_s: float
    median_s: float
    runs: int


def time_best(
    func: Callable[[], T], *, repeat: int = 3, min_total_s: float = 0.0, max_runs: int = 50
) -> Timed[T]:
    """Call ``func`` ``repeat`` times (more while their total is below ``min_total_s``).

    The machine may be shared, so the best of several runs is the figure least inflated by other
    processes; the median is kept beside it.

    Args:
        func: the work, without arguments.
        repeat: calls at least (>= 1).
        min_total_s: keep calling until the timed calls add up to this, s ...
        max_runs: ... but never more than this many calls.
    """
    if repeat < 1:
        raise ValueError(f"repeat must be >= 1, got {repeat}")
    start = time.perf_counter()
    value = func()
    times = [time.perf_counter() - start]
    while len(times) < repeat or (sum(times) < min_total_s and len(times) < max_runs):
        start = time.perf_counter()
        value = func()
        times.append(time.perf_counter() - start)
    return Timed(value=value, best_s=min(times), median_s=float(np.median(times)), runs=len(times))


@dataclass(frozen=True, slots=True)
class TickStats:
    """Statistics of per-tick compute times.

    Attributes:
        n_ticks: ticks timed.
        median_us: median, microseconds.
        p99_us: 99th percentile, microseconds.
        max_us: the longest tick, microseconds.
        mean_us: mean, microseconds.
    """

    n_ticks: int
    median_us: float
    p99_us: float
    max_us: float
    mean_us: float

    def to_dict(self) -> dict[str, float | int]:
        """A JSON-ready mapping."""
        return {
            "n_ticks": self.n_ticks,
            "median_us": self.median_us,
            "p99_us": self.p99_us,
            "max_us": self.max_us,
            "mean_us": self.mean_us,
        }


def tick_stats(durations_ns: Sequence[int] | np.ndarray) -> TickStats:
    """Median, p99, max and mean of tick durations given in nanoseconds."""
    values = np.asarray(durations_ns, dtype=np.float64) / 1e3
    if values.size == 0:
        raise ValueError("no ticks to summarise")
    return TickStats(
        n_ticks=int(values.size),
        median_us=float(np.median(values)),
        p99_us=float(np.percentile(values, 99)),
        max_us=float(values.max()),
        mean_us=float(values.mean()),
    )
