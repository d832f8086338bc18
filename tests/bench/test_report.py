"""The report's JSON: header, sections, targets; strict JSON; rendering from the mapping."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest
from rich.console import Console

from rimless.bench import (
    BenchReport,
    Section,
    capture_environment,
    json_ready,
    render_report,
    target,
    tick_stats,
    time_best,
)
from rimless.bench.targets import PLANNED, planned_target


def test_target_pass_fail_and_not_measured() -> None:
    assert target("a", "x", 2.0, ">=", 1.0, "x").status == "pass"
    assert target("a", "x", 0.5, ">=", 1.0, "x").status == "FAIL"
    assert target("a", "x", 0.5, "<=", 1.0, "x").passed is True
    missing = target("a", "x", None, "<=", 1.0, "x")
    assert missing.passed is None
    assert missing.status == "not measured"


def test_every_planned_target_exists() -> None:
    for names in PLANNED.values():
        for name in names:
            assert planned_target(name, None).name == name


def test_json_ready_makes_strict_json() -> None:
    data = json_ready({"a": math.nan, "b": (1.0, math.inf), "c": {"d": 2}})
    assert data == {"a": None, "b": [1.0, None], "c": {"d": 2}}
    json.dumps(data, allow_nan=False)


def test_tick_stats_and_time_best() -> None:
    stats = tick_stats([1000, 2000, 3000, 4000])
    assert stats.median_us == pytest.approx(2.5)
    assert stats.max_us == pytest.approx(4.0)
    assert stats.n_ticks == 4
    calls: list[int] = []

    def work() -> int:
        calls.append(1)
        return len(calls)

    timed = time_best(work, repeat=3)
    assert timed.runs == 3 == len(calls)
    assert timed.value == 3
    assert 0 <= timed.best_s <= timed.median_s


def test_report_json_has_header_sections_and_targets(tmp_path: Path) -> None:
    env = capture_environment(command="rimless bench --quick")
    section = Section(
        name="throughput",
        status="measured",
        data={"samples_per_s": 1.5e7, "speedup_vs_loop": math.nan},
        targets=(planned_target("throughput.samples_per_s", 1.5e7),),
    )
    report = BenchReport(environment=env, quick=True, sections={"throughput": section}, elapsed_s=1)
    path = tmp_path / "bench.json"
    report.write_json(path)
    data = json.loads(path.read_text("utf-8"))
    for key in ("schema", "mode", "date_utc", "command", "machine", "versions"):
        assert key in data
    assert data["mode"] == "quick"
    assert data["machine"]["cpu_count"] >= 1
    assert "numpy" in data["versions"]
    assert data["throughput"]["samples_per_s"] == 1.5e7
    assert data["throughput"]["speedup_vs_loop"] is None
    assert data["targets"][0]["status"] == "pass"
    console = Console(record=True, width=120)
    render_report(data, console=console)
    text = console.export_text()
    assert "rimless bench (quick)" in text
    assert "pass" in text
