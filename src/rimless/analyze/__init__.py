"""Campaign analysis: many recordings, every detector, metrics, one report.

:func:`run_campaign` drives :func:`analyze_file` (one recording: read, detect, evaluate, draw)
over a process pool or a Dask cluster, streaming the outputs. See ``docs/report.md``.
"""

from rimless.analyze.campaign import (
    REPORT_NAME,
    CampaignResult,
    expand_inputs,
    make_jobs,
    pooled_metrics,
    run_campaign,
)
from rimless.analyze.config import DEFAULT_DETECTORS, AnalyzeConfig, DetectorSpec, FileJob
from rimless.analyze.demo import DEMO_CASES, run_demo
from rimless.analyze.executors import default_jobs, iter_outcomes
from rimless.analyze.job import (
    WRONG_BY_KIND_KEYS,
    FileOutcome,
    MetricRecord,
    analyze_file,
    analyze_recording,
)
from rimless.analyze.labels import ContactLabels, labels_for, read_labels, write_labels
from rimless.analyze.present import (
    model_validation_html,
    params_html,
    print_summary,
    write_model_validation,
)
from rimless.analyze.validation import model_validation, semi_random_current

__all__ = [
    "DEFAULT_DETECTORS",
    "DEMO_CASES",
    "REPORT_NAME",
    "WRONG_BY_KIND_KEYS",
    "AnalyzeConfig",
    "CampaignResult",
    "ContactLabels",
    "DetectorSpec",
    "FileJob",
    "FileOutcome",
    "MetricRecord",
    "analyze_file",
    "analyze_recording",
    "default_jobs",
    "expand_inputs",
    "iter_outcomes",
    "labels_for",
    "make_jobs",
    "model_validation",
    "model_validation_html",
    "params_html",
    "pooled_metrics",
    "print_summary",
    "read_labels",
    "run_campaign",
    "run_demo",
    "semi_random_current",
    "write_labels",
    "write_model_validation",
]
