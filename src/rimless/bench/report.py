"""The result of a benchmark run: sections of figures, the targets, and where it ran.

A :class:`BenchReport` is what :func:`rimless.bench.run_bench` returns, what ``rimless bench
--json`` writes (:meth:`BenchReport.to_dict`, schema :data:`SCHEMA`) and what the terminal table
is rendered from.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from rimless.bench.environment import Environment
from rimless.bench.targets import Target

__all__ = ["SAMPLE_DEFINITION", "SCHEMA", "BenchReport", "Section", "json_ready"]

SCHEMA = "rimless-bench/1"
"""Identifies the layout of the JSON report."""

SAMPLE_DEFINITION = (
    "one sample = one time step of one motor (a 100 Hz recording of six motors has 600 samples "
    "per second of rover time)"
)


def json_ready(value: Any) -> Any:
    """``value`` with NaN and infinities as ``None`` and tuples as lists (strict JSON)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, Mapping):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_ready(v) for v in value]
    return value


@dataclass(frozen=True, slots=True)
class Section:
    """One part of the benchmark (quality, throughput, scaling, onboard, simulator).

    Attributes:
        name: the section's key in the JSON.
        status: ``"measured"``, or ``"not measured: <why>"``, or ``"failed: <error>"``.
        data: its figures, JSON-ready.
        targets: the targets it checks.
        elapsed_s: wall time the section took, s.
    """

    name: str
    status: str
    data: Mapping[str, Any] = field(default_factory=dict)
    targets: tuple[Target, ...] = ()
    elapsed_s: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "data", MappingProxyType(dict(self.data)))

    @property
    def measured(self) -> bool:
        """Whether the section produced figures."""
        return self.status == "measured"

    @property
    def failed(self) -> bool:
        """Whether the section raised an error (a bug or a broken dependency)."""
        return self.status.startswith("failed")


@dataclass(frozen=True, slots=True)
class BenchReport:
    """A whole benchmark run.

    Attributes:
        environment: machine, versions, date, command.
        quick: whether it was the ``--quick`` run.
        sections: section name -> section, in run order.
        elapsed_s: wall time of the whole run, s.
    """

    environment: Environment
    quick: bool
    sections: Mapping[str, Section]
    elapsed_s: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "sections", MappingProxyType(dict(self.sections)))

    @property
    def targets(self) -> tuple[Target, ...]:
        """Every section's targets, in order."""
        return tuple(t for s in self.sections.values() for t in s.targets)

    def to_dict(self) -> dict[str, Any]:
        """The JSON report: header, one object per section, and the list of targets."""
        out: dict[str, Any] = {
            "schema": SCHEMA,
            "mode": "quick" if self.quick else "full",
            "date_utc": self.environment.date_utc,
            "command": self.environment.command,
            "machine": {
                "hostname": self.environment.hostname,
                "cpu_model": self.environment.cpu_model,
                "cpu_count": self.environment.cpu_count,
                "memory_total_bytes": self.environment.memory_total_bytes,
                "os": self.environment.os,
                "summary": self.environment.summary(),
            },
            "versions": {"python": self.environment.python, **self.environment.versions},
            "sample_definition": SAMPLE_DEFINITION,
            "elapsed_s": self.elapsed_s,
        }
        for name, section in self.sections.items():
            out[name] = {
                "status": section.status,
                "elapsed_s": section.elapsed_s,
                **section.data,
                "targets": [t.to_dict() for t in section.targets],
            }
        out["targets"] = [t.to_dict() for t in self.targets]
        return json_ready(out)  # type: ignore[no-any-return]

    def write_json(self, path: Path) -> None:
        """Write :meth:`to_dict` to ``path`` (the caller handles atomicity and overwriting)."""
        path.write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
