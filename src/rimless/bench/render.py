"""The terminal form of a benchmark report: rich tables, rendered from the JSON-ready mapping.

Rendering from :meth:`BenchReport.to_dict` (not the objects) means a saved ``--json`` file
renders the same way as a fresh run.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from rich.console import Console, Group, RenderableType
from rich.table import Table
from rich.text import Text

__all__ = ["WIDTH", "render_report", "report_renderables"]

WIDTH = 120
"""Columns of the rendered tables when the output is not a terminal (files, CI logs)."""

_METRICS = (
    ("accuracy", "acc", "{:.3f}"),
    ("f1", "F1", "{:.3f}"),
    ("touchdown_recall", "TD recall", "{:.3f}"),
    ("false_touchdown_rate", "false TD", "{:.3f}"),
    ("latency_ms_median", "lat. med ms", "{:.0f}"),
    ("latency_ms_p95", "lat. p95 ms", "{:.0f}"),
)


def _fmt(value: Any, pattern: str = "{:.3g}") -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, int | float):
        return pattern.format(value)
    return str(value)


def _si(value: Any, unit: str = "") -> str:
    if not isinstance(value, int | float) or isinstance(value, bool):
        return "-"
    for factor, prefix in ((1e9, "G"), (1e6, "M"), (1e3, "k")):
        if abs(value) >= factor:
            return f"{value / factor:.3g} {prefix}{unit}"
    return f"{value:.3g} {unit}".rstrip()


def _bytes(value: Any) -> str:
    if not isinstance(value, int | float):
        return "-"
    for factor, prefix in ((2**30, "GiB"), (2**20, "MiB"), (2**10, "KiB")):
        if abs(value) >= factor:
            return f"{value / factor:.1f} {prefix}"
    return f"{value:.0f} B"


def _short(name: str) -> str:
    """``calculated/offline`` -> ``calc/off``: keeps the tables within 120 columns."""
    method, _, mode = name.partition("/")
    method = {"calculated": "calc"}.get(method, method)
    return f"{method}/{mode[:3]}" if mode else method


def _header(report: Mapping[str, Any]) -> RenderableType:
    machine = report.get("machine", {})
    versions = report.get("versions", {})
    table = Table(title=f"rimless bench ({report.get('mode', '?')})", show_header=False)
    table.add_column("key", style="bold")
    table.add_column("value")
    table.add_row("date (UTC)", str(report.get("date_utc", "-")))
    table.add_row("command", str(report.get("command", "-")))
    table.add_row("machine", str(machine.get("summary", "-")))
    table.add_row("host", str(machine.get("hostname", "-")))
    table.add_row("versions", ", ".join(f"{k} {v}" for k, v in versions.items()))
    table.add_row("sample", str(report.get("sample_definition", "-")))
    table.add_row("run time", f"{_fmt(report.get('elapsed_s'), '{:.0f}')} s")
    return table


def _status_line(name: str, section: Mapping[str, Any]) -> RenderableType | None:
    status = str(section.get("status", "missing"))
    if status == "measured":
        return None
    return Text(f"{name}: {status}", style="yellow" if status.startswith("not") else "red")


def _metric_table(
    title: str, first: str, rows: Iterable[tuple[str, str, Mapping[str, Any]]]
) -> Table:
    # one row per (label, gain, pooled metrics), one column per entry of _METRICS
    table = Table(title=title)
    table.add_column(first)
    table.add_column("gain", justify="right")
    for _, label, _ in _METRICS:
        table.add_column(label, justify="right")
    for label, gain, metrics in rows:
        cells = [_fmt(metrics.get(key), pattern) for key, _, pattern in _METRICS]
        table.add_row(label, gain, *cells)
    return table


def _quality(section: Mapping[str, Any]) -> RenderableType:
    gains = [str(g) for g in section.get("current_gains", [])]
    gain_note = " at each run's own gain" if gains == ["own"] else ""
    table = _metric_table(
        f"Detection quality, suite '{section.get('suite', '?')}' "
        f"({len(section.get('cases', []))} cases, pooled over cases and wheels{gain_note})",
        "detector",
        (
            (_short(name), gain, det.get("by_gain", {}).get(gain, {}))
            for name, det in section.get("detectors", {}).items()
            for gain in gains or list(det.get("by_gain", {}))
        ),
    )
    prob = section.get("ours_probability", {})
    if prob:
        where = "all cases" if gains == ["own"] else "driving cases"
        parts = [
            f"gain {g}: Brier {_fmt(s.get('brier'), '{:.3f}')} "
            f"(its 0/1 decision {_fmt(s.get('brier_decision'), '{:.3f}')}), "
            f"log loss {_fmt(s.get('log_loss'), '{:.3f}')}"
            for g, s in prob.items()
        ]
        table.caption = f"ours/onl contact probability, {where}: " + "; ".join(parts)
    return table


def _quality_errors(section: Mapping[str, Any]) -> RenderableType:
    # ours online on the driving cases: its wrong samples by kind, per cent of the scored ones
    wrong = section.get("ours_wrong_by_kind", {})
    if not wrong:
        return Text("")
    table = Table(
        title="Where ours/onl errs",
        caption="driving cases: wrong decisions by kind, % of the scored samples",
    )
    table.add_column("kind")
    for gain in wrong:
        table.add_column(f"gain {gain}", justify="right")
    kinds = list(next(iter(wrong.values())))
    for kind in kinds:
        cells = [
            _fmt(None if v.get(kind) is None else 100.0 * v[kind], "{:.2f}") for v in wrong.values()
        ]
        table.add_row(kind, *cells)
    return table


def _quality_cases(section: Mapping[str, Any]) -> RenderableType:
    detectors = section.get("detectors", {})
    gain = section.get("per_case_gain", "1")
    where = "its own gain" if gain == "own" else f"current gain {gain}"
    table = Table(title=f"Per case ({where}): F1 | touchdown recall")
    table.add_column("case")
    for name in detectors:
        table.add_column(_short(name), justify="right")
    for case in section.get("cases", []):
        cells = []
        for det in detectors.values():
            m = det.get("per_case", {}).get(case, {})
            f1 = _fmt(m.get("f1"), "{:.2f}")
            cells.append(f"{f1} | {_fmt(m.get('touchdown_recall'), '{:.2f}')}")
        table.add_row(case, *cells)
    return table


def _robustness(section: Mapping[str, Any]) -> RenderableType:
    table = _metric_table(
        f"Robustness: {section.get('detector', '?')}, driving cases of suite "
        f"'{section.get('suite', '?')}' ({section.get('runs', '?')} runs), perturbed sensors",
        "perturbation",
        (
            (name, gain, metrics)
            for name, entry in section.get("perturbations", {}).items()
            for gain, metrics in entry.get("by_gain", {}).items()
        ),
    )
    table.caption = "; ".join(
        f"{name}: {entry.get('description', '')}"
        for name, entry in section.get("perturbations", {}).items()
    )
    return table


def _throughput(section: Mapping[str, Any]) -> RenderableType:
    table = Table(title="Offline throughput (read, filter, model, detect, short-contact filter)")
    table.add_column("what")
    table.add_column("samples/s", justify="right")
    table.add_column("input", justify="right")
    table.add_column("time", justify="right")
    for name, row in section.get("per_detector", {}).items():
        table.add_row(
            f"pipeline, {name}",
            _si(row.get("samples_per_s")),
            _si(row.get("n_samples")),
            f"{_fmt(row.get('best_s'), '{:.3f}')} s",
        )
    loop = section.get("loop", {})
    if loop:
        table.add_row(
            "thesis loop (benchmarks/thesis_loop.py)",
            _si(loop.get("samples_per_s")),
            _si(loop.get("n_samples")),
            f"{_fmt(loop.get('best_s'), '{:.3f}')} s",
        )
    table.caption = (
        f"headline ({section.get('detector', '?')}): {_si(section.get('samples_per_s'))} "
        f"samples/s, {_fmt(section.get('speedup_vs_loop'), '{:.0f}')}x the loop"
    )
    return table


def _scaling(section: Mapping[str, Any]) -> RenderableType:
    table = Table(title="Scaling (synthetic canonical HDF5, one fresh process per row)")
    cols = ("rover time", "samples", "file", "time", "samples/s", "peak alloc", "x file", "RSS+")
    for col in cols:
        table.add_column(col, justify="right")
    table.caption = (
        f"chunks of {_fmt(section.get('chunk_samples'), '{:.0f}')} time steps; time ~ length^"
        f"{_fmt(section.get('time_exponent'), '{:.2f}')}"
    )
    for row in section.get("rows", []):
        table.add_row(
            str(row.get("label", "-")),
            _si(row.get("n_samples")),
            _bytes(row.get("file_bytes")),
            f"{_fmt(row.get('elapsed_s'), '{:.2f}')} s",
            _si(row.get("samples_per_s")),
            _bytes(row.get("peak_alloc_bytes")),
            _fmt(row.get("memory_ratio"), "{:.2f}"),
            _bytes(row.get("peak_rss_growth_bytes")),
        )
    return table


def _onboard(section: Mapping[str, Any]) -> RenderableType:
    table = Table(
        title=f"Onboard: streaming detector, one tick = one sample of "
        f"{section.get('motors', '?')} motors (budget {_fmt(section.get('budget_us'), '{:.0f}')}"
        " us at 100 Hz)"
    )
    for col in ("detector", "ticks", "median us", "p99 us", "max us", "every pass's median us"):
        table.add_column(col, justify="right" if col != "detector" else "left")
    for name, tick in section.get("per_detector", {}).items():
        star = " (target)" if name == section.get("detector") else ""
        medians = tick.get("pass_medians_us") or []
        table.add_row(
            f"{name}{star}",
            _fmt(tick.get("n_ticks"), "{:.0f}"),
            _fmt(tick.get("median_us"), "{:.1f}"),
            _fmt(tick.get("p99_us"), "{:.1f}"),
            _fmt(tick.get("max_us"), "{:.0f}"),
            " / ".join(_fmt(v, "{:.0f}") for v in medians) or "-",
        )
    table.caption = (
        "the pass with the least median of each detector's passes, each with a fresh core; "
        f"DDS latency: {section.get('dds_latency', '-')}"
    )
    return table


def _simulator(section: Mapping[str, Any]) -> RenderableType:
    table = Table(title="Simulator real-time factor (whole rover)")
    table.add_column("case")
    table.add_column("rover time", justify="right")
    table.add_column("wall time", justify="right")
    table.add_column("real-time factor", justify="right")
    table.add_row(
        str(section.get("case", "-")),
        f"{_fmt(section.get('duration_s'), '{:.0f}')} s",
        f"{_fmt(section.get('wall_s'), '{:.2f}')} s",
        f"{_fmt(section.get('real_time_factor'), '{:.1f}')}x",
    )
    return table


def _targets(report: Mapping[str, Any]) -> RenderableType:
    table = Table(title="Targets (reported, never enforced)")
    table.add_column("target")
    table.add_column("measured", justify="right")
    table.add_column("bound", justify="right")
    table.add_column("status")
    styles = {"pass": "green", "FAIL": "red", "not measured": "yellow"}
    for t in report.get("targets", []):
        status = str(t.get("status", "-"))
        unit = str(t.get("unit", ""))
        table.add_row(
            str(t.get("description", t.get("name", "-"))),
            f"{_fmt(t.get('value'), '{:.4g}')} {unit}".strip(),
            f"{t.get('comparison', '')} {_fmt(t.get('threshold'), '{:.4g}')} {unit}".strip(),
            Text(status, style=styles.get(status, "")),
        )
    return table


_SECTIONS = {
    "quality": (_quality, _quality_errors, _quality_cases),
    "generalization": (_quality, _quality_cases),
    "robustness": (_robustness,),
    "throughput": (_throughput,),
    "scaling": (_scaling,),
    "onboard": (_onboard,),
    "simulator": (_simulator,),
}


def report_renderables(report: Mapping[str, Any]) -> list[RenderableType]:
    """The header, one table per measured section, status lines for the rest, the targets."""
    parts: list[RenderableType] = [_header(report)]
    for name, renderers in _SECTIONS.items():
        section = report.get(name)
        if not isinstance(section, Mapping):
            continue
        line = _status_line(name, section)
        if line is not None:
            parts.append(line)
            continue
        parts.extend(render(section) for render in renderers)
    if report.get("targets"):
        parts.append(_targets(report))
    return parts


def render_report(report: Mapping[str, Any], *, console: Console | None = None) -> None:
    """Print the report's tables on ``console`` (default: a new rich console on stdout)."""
    out = console if console is not None else Console(width=WIDTH)
    out.print(Group(*report_renderables(report)))
