"""Targets: a measured figure, the bound it should meet, and whether it does.

Benchmarks report whether a target passes; they never fail a build on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

__all__ = [
    "PLANNED",
    "QUALITY_GAINS",
    "QUALITY_METRICS",
    "Comparison",
    "Target",
    "planned_target",
    "target",
]

Comparison = Literal[">=", "<="]


@dataclass(frozen=True, slots=True)
class Target:
    """One target of the benchmark.

    Attributes:
        name: a short key (``throughput.samples_per_s``).
        description: what the figure is, in words.
        value: the measured figure, or ``None`` if it was not measured.
        threshold: the bound.
        comparison: ``">="`` (at least) or ``"<="`` (at most).
        unit: the unit of ``value`` and ``threshold``.
        note: why it was not measured, or what to read it with.
    """

    name: str
    description: str
    value: float | None
    threshold: float
    comparison: Comparison
    unit: str
    note: str = ""

    @property
    def passed(self) -> bool | None:
        """True / False, or ``None`` when the figure was not measured."""
        if self.value is None:
            return None
        if self.comparison == ">=":
            return self.value >= self.threshold
        return self.value <= self.threshold

    @property
    def status(self) -> str:
        """``"pass"``, ``"FAIL"`` or ``"not measured"``."""
        passed = self.passed
        if passed is None:
            return "not measured"
        return "pass" if passed else "FAIL"

    def to_dict(self) -> dict[str, object]:
        """A JSON-ready mapping, with ``passed`` (bool or null) and ``status``."""
        return {
            "name": self.name,
            "description": self.description,
            "value": self.value,
            "threshold": self.threshold,
            "comparison": self.comparison,
            "unit": self.unit,
            "passed": self.passed,
            "status": self.status,
            "note": self.note,
        }


def target(
    name: str,
    description: str,
    value: float | None,
    comparison: Comparison,
    threshold: float,
    unit: str,
    *,
    note: str = "",
) -> Target:
    """Shorthand for :class:`Target` in reading order: value, comparison, threshold."""
    return Target(
        name=name,
        description=description,
        value=None if value is None else float(value),
        threshold=float(threshold),
        comparison=comparison,
        unit=unit,
        note=note,
    )


_SPECS: dict[str, tuple[str, Comparison, float, str]] = {
    "throughput.samples_per_s": (
        "offline pipeline throughput, six motors",
        ">=",
        1e7,
        "samples/s",
    ),
    "throughput.speedup_vs_loop": ("offline pipeline vs the thesis loop", ">=", 100.0, "x"),
    "scaling.time_exponent": (
        "scaling: exponent of time vs length (1 = linear)",
        "<=",
        1.1,
        "",
    ),
    "scaling.memory_ratio_max": (
        "scaling: peak memory / input file size, worst row",
        "<=",
        3.0,
        "x",
    ),
    "onboard.tick_median_us": ("onboard: streaming detector, median tick", "<=", 200.0, "us"),
    "onboard.tick_p99_us": ("onboard: p99 tick within a 100 Hz tick", "<=", 10000.0, "us"),
    "simulator.real_time_factor": ("simulator: real-time factor, whole rover", ">=", 50.0, "x"),
}

_QUALITY: tuple[tuple[str, str, Comparison, float, str], ...] = (
    ("accuracy", "accuracy", ">=", 0.97, ""),
    ("f1", "F1", ">=", 0.97, ""),
    ("touchdown_recall", "touchdown recall", ">=", 0.95, ""),
    ("false_touchdown_rate", "false touchdowns / true", "<=", 0.05, ""),
    ("latency_ms_median", "touchdown latency, median", "<=", 30.0, "ms"),
    ("latency_ms_p95", "touchdown latency, p95", "<=", 60.0, "ms"),
)
"""Issue 4's targets for our detector, causal, pooled over the driving cases, at each gain."""

QUALITY_GAINS = ("1", "0.1")
QUALITY_METRICS = tuple(k[0] for k in _QUALITY)

for _gain in QUALITY_GAINS:
    for _key, _words, _cmp, _bound, _unit in _QUALITY:
        _SPECS[f"quality.ours_online.gain_{_gain}.{_key}"] = (
            f"ours (online), driving cases, gain {_gain}: {_words}",
            _cmp,
            _bound,
            _unit,
        )

PLANNED: dict[str, tuple[str, ...]] = {
    "quality": tuple(
        f"quality.ours_online.gain_{g}.{k[0]}" for g in QUALITY_GAINS for k in _QUALITY
    ),
    "throughput": ("throughput.samples_per_s", "throughput.speedup_vs_loop"),
    "scaling": ("scaling.time_exponent", "scaling.memory_ratio_max"),
    "onboard": ("onboard.tick_median_us", "onboard.tick_p99_us"),
    "simulator": ("simulator.real_time_factor",),
}
"""Section name -> the names of the targets it checks (listed even when not measured)."""


def planned_target(name: str, value: float | None, *, note: str = "") -> Target:
    """The target ``name`` (a key of :data:`PLANNED`'s lists) with its measured ``value``."""
    description, comparison, threshold, unit = _SPECS[name]
    return target(name, description, value, comparison, threshold, unit, note=note)
