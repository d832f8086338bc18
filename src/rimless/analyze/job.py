"""One recording's analysis: read, run every detector, score, draw. Runs in a worker.

:func:`analyze_file` never raises for a bad file: it returns a :class:`FileOutcome` with
``ok=False`` and the error message, so one broken recording cannot stop a campaign. The
outcome is small and picklable (metrics, the report section as HTML text, PNG bytes): the
parent process (or a Dask client) writes it out and forgets it.
"""

from __future__ import annotations

import time
import traceback
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from rimless.analyze.config import AnalyzeConfig, FileJob
from rimless.errors import RimlessError
from rimless.evaluate import ERROR_KINDS
from rimless.recording import Recording

__all__ = [
    "TABLE_METRICS",
    "WRONG_BY_KIND_KEYS",
    "FileOutcome",
    "MetricRecord",
    "analyze_file",
    "analyze_recording",
]

MetricValue = float | int | None


@dataclass(frozen=True, slots=True)
class MetricRecord:
    """The metrics of one detector on one wheel (``wheel="all"``: pooled over the wheels)."""

    detector: str
    method: str
    online: bool
    wheel: str
    values: dict[str, MetricValue]


@dataclass(frozen=True, slots=True)
class FileOutcome:
    """What a worker returns for one recording.

    Attributes:
        job: the job it answers.
        ok: whether the recording was analysed (``False``: ``error`` says why).
        error: the error message of a failed file (or of failed detectors, one per line).
        n_samples, duration_s, sample_rate_hz: the recording's size.
        truth: where the truth came from (``"ground truth"``, ``"labels: <file>"``) or None.
        metrics: per detector and wheel (empty without a truth).
        latencies_ms: detector label -> latencies of its matched touchdowns, ms.
        section_html: the recording's report section.
        pngs: (name, PNG bytes) of its figures, if PNGs were asked for.
        elapsed_s: the worker's wall time for this file.
    """

    job: FileJob
    ok: bool
    error: str | None = None
    n_samples: int = 0
    duration_s: float = 0.0
    sample_rate_hz: float = 0.0
    truth: str | None = None
    metrics: tuple[MetricRecord, ...] = ()
    latencies_ms: dict[str, list[float]] = field(default_factory=dict)
    section_html: str = ""
    pngs: tuple[tuple[str, bytes], ...] = ()
    elapsed_s: float = 0.0


def _message(exc: BaseException) -> str:
    if isinstance(exc, RimlessError):
        return str(exc)
    tb = traceback.extract_tb(exc.__traceback__)
    where = f" (at {tb[-1].filename}:{tb[-1].lineno})" if tb else ""
    return f"{type(exc).__name__}: {exc}{where}"


def _truth(
    recording: Recording, job: FileJob
) -> tuple[dict[str, np.ndarray], str | None, list[str]]:
    """Truth per wheel on the recording's samples, where it came from, and notes."""
    notes: list[str] = []
    if job.labels_path is not None:
        from rimless.analyze.labels import read_labels
        from rimless.evaluate import align_labels

        labels = read_labels(job.labels_path)
        truth: dict[str, np.ndarray] = {}
        for wheel, values in labels.contact.items():
            if wheel not in recording.motors:
                notes.append(f"labels column {wheel!r} is not a motor of the recording: ignored")
                continue
            truth[wheel] = align_labels(labels.time_s, values, recording.time_s)
        if not truth:
            raise RimlessError(
                f"{job.labels_path}: no labels column names a motor of {recording.source} "
                f"(motors {', '.join(recording.motor_ids)})"
            )
        if recording.ground_truth_contact:
            notes.append("the file's own ground truth is ignored: labels given")
        return truth, f"labels: {job.labels_path}", notes
    if recording.ground_truth_contact:
        truth = {k: np.asarray(v) for k, v in recording.ground_truth_contact.items()}
        return truth, "ground truth in the recording", notes
    notes.append("no ground truth and no labels: detections only, no metrics")
    return {}, None, notes


def _observable(recording: Recording, wheel: str) -> np.ndarray:
    obs = recording.observable(wheel)
    if recording.valid is not None:
        obs = obs & np.asarray(recording.valid, dtype=bool)
    return obs


def analyze_recording(recording: Recording, job: FileJob, config: AnalyzeConfig) -> FileOutcome:
    """Analyse an in-memory recording (see :func:`analyze_file`); raises on a bad recording."""
    from rimless.detect import Calibration, calibrate, detect
    from rimless.detect.result import LAYER_WARM_UP
    from rimless.evaluate import evaluate
    from rimless.io import long_gap_note
    from rimless.params import load_params
    from rimless.report import (
        DetectorView,
        RecordingView,
        WheelView,
        figure_png,
        recording_section,
        wheel_figure,
    )

    start = time.perf_counter()
    params = load_params(job.params_path)
    truth, truth_source, notes = _truth(recording, job)
    gaps = long_gap_note(recording)
    if gaps is not None:
        notes.append(gaps)
    observable = {w: _observable(recording, w) for w in recording.motor_ids}
    results: dict[str, Any] = {}
    errors: list[str] = []
    # the thesis detectors offline calibrate themselves on the whole recording, as detect()
    # does without a calibration: fitted once (by the first that needs it), shared by all
    shared: Calibration | None = None
    for spec in config.detectors:
        try:
            calibration = None
            if spec.method != "ours" and not spec.online:
                if shared is None:
                    shared = calibrate([recording], params=params).calibration
                calibration = shared
            results[spec.label] = detect(
                recording,
                method=spec.method,
                online=spec.online,
                params=params,
                calibration=calibration,
            )
        except Exception as exc:  # one detector failing must not hide the others
            errors.append(f"{spec.label}: {_message(exc)}")
    if not results:
        raise RimlessError(f"{recording.source}: every detector failed: " + "; ".join(errors))
    evaluations: dict[str, Any] = {}
    if truth:
        kwargs: dict[str, Any] = {}
        if config.match_window_s is not None:
            kwargs["match_window_s"] = config.match_window_s
        for label, result in results.items():
            evaluations[label] = evaluate(
                truth,
                {w: result.contact[w] for w in truth},
                sample_rate_hz=recording.sample_rate_hz,
                observable={w: observable[w] for w in truth},
                **kwargs,
            )
    records: list[MetricRecord] = []
    latencies: dict[str, list[float]] = {}
    spec_of = {s.label: s for s in config.detectors}
    for label, ev in evaluations.items():
        spec = spec_of[label]
        pooled = ev.pooled.to_dict() | _wrong_by_kind_values(ev.wrong_by_kind())
        records.append(MetricRecord(label, spec.method, spec.online, "all", pooled))
        for wheel in sorted(ev.per_wheel):
            m = ev.per_wheel[wheel].to_dict() | _wrong_by_kind_values(ev.wrong_by_kind(wheel))
            records.append(MetricRecord(label, spec.method, spec.online, wheel, m))
        latencies[label] = [float(x) for w in sorted(ev.latencies_ms) for x in ev.latencies_ms[w]]
    wheels = []
    for wheel in recording.motor_ids:
        trace = recording.motors[wheel]
        dets = []
        for label, result in results.items():
            tr = result.traces.get(wheel) if result.traces else None
            err = None
            if label in evaluations and wheel in evaluations[label].error_timeline:
                err = np.asarray(evaluations[label].error_timeline[wheel], dtype=np.float64)
                err = np.where(evaluations[label].observable[wheel], err, np.nan)
            dets.append(
                DetectorView(
                    label=label,
                    contact=np.asarray(result.contact[wheel], dtype=np.float64),
                    error=err,
                    free_current_a=None if tr is None else tr.free_current_a,
                    contact_current_a=None if tr is None else tr.contact_current_a,
                    filtered_current_a=None if tr is None else tr.filtered_current_a,
                    learning=None if tr is None or tr.layer is None else tr.layer == LAYER_WARM_UP,
                )
            )
        wheels.append(
            WheelView(
                wheel_id=wheel,
                time_s=recording.time_s,
                current_a=trace.current_a,
                detectors=tuple(dets),
                truth=None if wheel not in truth else np.asarray(truth[wheel], dtype=np.float64),
                observable=None if trace.enabled is None else observable[wheel],
            )
        )
    table = _metrics_table(records)
    if truth_source:
        notes.insert(0, f"truth: {truth_source}")
    notes.extend(f"detector failed: {e}" for e in errors)
    view = RecordingView(
        key=job.key,
        title=job.display_title,
        source=recording.source,
        wheels=tuple(wheels),
        metrics=table,
        notes=tuple(notes),
        attrs=dict(recording.attrs),
    )
    pooled_f1 = [
        float(v) for r in records if r.wheel == "all" and (v := r.values.get("f1")) is not None
    ]
    badge = ""
    if errors:
        badge = '<span class="bad">detector errors</span>'
    elif pooled_f1:
        badge = f'<span class="ok">best F1 {max(pooled_f1):.3f}</span>'
    section = recording_section(view, max_points=config.max_points, status=badge)
    pngs: list[tuple[str, bytes]] = []
    if config.png:
        for w in wheels:
            fig = wheel_figure(w, max_points=max(config.max_points, 8000))
            fig.update_layout(title={"text": f"{job.display_title}: wheel {w.wheel_id}"})
            pngs.append((f"wheel_{w.wheel_id}.png", figure_png(fig)))
    return FileOutcome(
        job=job,
        ok=True,
        error="\n".join(errors) or None,
        n_samples=len(recording),
        duration_s=recording.duration_s,
        sample_rate_hz=recording.sample_rate_hz,
        truth=truth_source,
        metrics=tuple(records),
        latencies_ms=latencies,
        section_html=section,
        pngs=tuple(pngs),
        elapsed_s=time.perf_counter() - start,
    )


TABLE_METRICS = (
    "accuracy",
    "f1",
    "balanced_accuracy",
    "precision",
    "recall",
    "iou",
    "touchdown_recall",
    "false_touchdown_rate",
    "latency_ms_median",
    "latency_ms_p95",
)
"""The metrics the report's tables show, in their order."""


WRONG_BY_KIND_KEYS = tuple("wrong_" + kind.replace(" ", "_") for kind in ERROR_KINDS)
"""The metric keys of each record's wrong scored samples by kind
(:meth:`rimless.evaluate.Evaluation.wrong_by_kind`), in the order of
:data:`rimless.evaluate.ERROR_KINDS`: counts, summed over files when pooled."""


def _wrong_by_kind_values(wrong: dict[str, int]) -> dict[str, MetricValue]:
    """:meth:`rimless.evaluate.Evaluation.wrong_by_kind` as record values
    (:data:`WRONG_BY_KIND_KEYS`)."""
    return {key: wrong[kind] for key, kind in zip(WRONG_BY_KIND_KEYS, ERROR_KINDS, strict=True)}


def _metrics_table(records: list[MetricRecord]) -> Any:
    from rimless.report import MetricTable

    rows = []
    for r in records:
        cells: list[str | int | float | None] = [r.detector, r.wheel]
        for m in TABLE_METRICS:
            v = r.values.get(m)
            cells.append(None if v is None else (float(v) if isinstance(v, float) else v))
        cells.append(r.values.get("touchdowns_true"))
        rows.append(tuple(cells))
    return MetricTable(
        columns=("detector", "wheel", *TABLE_METRICS, "touchdowns"), rows=tuple(rows)
    )


def analyze_file(job: FileJob, config: AnalyzeConfig) -> FileOutcome:
    """Read and analyse one recording; any failure becomes ``FileOutcome(ok=False)``."""
    start = time.perf_counter()
    try:
        from rimless.io import read_recording

        recording = read_recording(job.path)
        return analyze_recording(recording, job, config)
    except Exception as exc:
        return FileOutcome(
            job=job, ok=False, error=_message(exc), elapsed_s=time.perf_counter() - start
        )
