"""Benchmarks: detection quality, throughput, scaling, onboard tick time, simulator speed.

``rimless bench`` prints the figures (and writes them as JSON); they are reported, never
enforced. See ``docs/benchmarks.md`` for what each figure means and how it is measured.
"""

from rimless.bench.environment import Environment, capture_environment
from rimless.bench.memory import current_rss_bytes, peak_rss_bytes, reset_peak_rss, run_isolated
from rimless.bench.render import render_report, report_renderables
from rimless.bench.report import SAMPLE_DEFINITION, SCHEMA, BenchReport, Section, json_ready
from rimless.bench.runner import SECTIONS, run_bench
from rimless.bench.targets import Target, target
from rimless.bench.timing import TickStats, Timed, tick_stats, time_best

__all__ = [
    "SAMPLE_DEFINITION",
    "SCHEMA",
    "SECTIONS",
    "BenchReport",
    "Environment",
    "Section",
    "Target",
    "TickStats",
    "Timed",
    "capture_environment",
    "current_rss_bytes",
    "json_ready",
    "peak_rss_bytes",
    "render_report",
    "report_renderables",
    "reset_peak_rss",
    "run_bench",
    "run_isolated",
    "target",
    "tick_stats",
    "time_best",
]
