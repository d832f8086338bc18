"""A campaign: many recordings analysed in parallel into one report, CSV and JSON.

Output directory (``docs/report.md``)::

    DIR/report.html    the self-contained interactive report
    DIR/metrics.csv    one row per file, detector and wheel ("all": pooled over wheels)
    DIR/metrics.json   the same per file, plus the campaign's pooled metrics
    DIR/png/...        with png=True: one PNG per figure

Everything streams: each outcome is written out as it arrives (its section, its CSV rows, its
JSON entry, its PNGs) and dropped, and the pooled metrics are running sums (a latency
histogram with 1 ms bins for the pooled median and 95th percentile), so the parent's memory
does not grow with the number of files. Outputs appear under their names only when complete.
"""

from __future__ import annotations

import contextlib
import csv
import glob
import io
import json
import math
import os
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import numpy as np

from rimless.analyze.config import AnalyzeConfig, FileJob
from rimless.analyze.executors import iter_outcomes
from rimless.analyze.job import TABLE_METRICS, WRONG_BY_KIND_KEYS, FileOutcome, MetricValue
from rimless.analyze.labels import labels_for
from rimless.errors import OutputExistsError, RimlessError

if TYPE_CHECKING:
    from rimless.report import ReportWriter

__all__ = [
    "REPORT_NAME",
    "CampaignResult",
    "expand_inputs",
    "make_jobs",
    "pooled_metrics",
    "run_campaign",
]

REPORT_NAME = "report.html"
CSV_NAME = "metrics.csv"
JSON_NAME = "metrics.json"
_COUNT_KEYS = (
    "true_positive",
    "false_positive",
    "true_negative",
    "false_negative",
    "touchdowns_true",
    "touchdowns_matched",
    "touchdowns_false",
    *WRONG_BY_KIND_KEYS,
)
_CSV_METRICS = (
    "accuracy",
    "precision",
    "recall",
    "f1",
    "balanced_accuracy",
    "iou",
    "n_samples",
    *_COUNT_KEYS[:4],
    "touchdowns_true",
    "touchdowns_matched",
    "touchdowns_missed",
    "touchdowns_false",
    "touchdown_recall",
    "false_touchdown_rate",
    "latency_ms_median",
    "latency_ms_p95",
    *WRONG_BY_KIND_KEYS,
)
_LAT_MIN_MS = -5000
_LAT_MAX_MS = 10000


def _is_recording_dir(path: Path) -> bool:
    return path.is_dir() and (path / "metadata.yaml").is_file()


def expand_inputs(patterns: Sequence[str]) -> list[Path]:
    """Files (or rosbag2 directories) named or matched by ``patterns`` (``**`` recurses).

    A directory that is not a rosbag2 bag contributes the recordings in it (``*.h5``,
    ``*.hdf5``, ``*.csv``, ``*.mcap``, ``*.db3``). Order: as given, each pattern sorted;
    duplicates dropped. A pattern that matches nothing raises :class:`RimlessError`.
    """
    out: list[Path] = []
    seen: set[Path] = set()
    for pattern in patterns:
        p = Path(pattern)
        if p.exists():
            if p.is_dir() and not _is_recording_dir(p):
                matches = sorted(
                    q
                    for q in p.iterdir()
                    if q.suffix.lower() in (".h5", ".hdf5", ".csv", ".mcap", ".db3")
                    and not q.name.endswith(".labels.csv")
                )
            else:
                matches = [p]
        else:
            matches = sorted(Path(m) for m in glob.glob(pattern, recursive=True))
        if not matches:
            raise RimlessError(f"{pattern}: no such file, and the pattern matches nothing")
        for m in matches:
            key = m.resolve()
            if key not in seen:
                seen.add(key)
                out.append(m)
    return out


def make_jobs(
    paths: Sequence[Path],
    *,
    labels: Sequence[Path] = (),
    params: Sequence[Path | None] = (None,),
) -> list[FileJob]:
    """One job per recording and parameter file (several parameter files: a sweep).

    Labels are matched by stem (:func:`~rimless.analyze.labels.labels_for`); with one
    recording and one labels file they belong together whatever their names.
    """
    for candidate in labels:
        if not candidate.exists():
            raise RimlessError(f"{candidate}: labels file or directory not found")
    jobs: list[FileJob] = []
    params_list = list(params) or [None]
    for path in paths:
        if len(paths) == 1 and len(labels) == 1 and labels[0].is_file():
            lab: Path | None = labels[0]
        else:
            lab = labels_for(path, labels) if labels else None
        for par in params_list:
            title = path.name if len(params_list) == 1 else f"{path.name} [{par or 'SCOUT'}]"
            jobs.append(
                FileJob(
                    index=len(jobs),
                    path=str(path),
                    labels_path=None if lab is None else str(lab),
                    params_path=None if par is None else str(par),
                    title=title,
                )
            )
    return jobs


@dataclass
class _Pooled:
    """Running sums of one detector over the campaign."""

    counts: dict[str, int] = field(default_factory=lambda: dict.fromkeys(_COUNT_KEYS, 0))
    latency_hist: np.ndarray = field(
        default_factory=lambda: np.zeros(_LAT_MAX_MS - _LAT_MIN_MS + 1, dtype=np.int64)
    )
    n_files: int = 0

    def add(self, values: dict[str, MetricValue], latencies_ms: Sequence[float]) -> None:
        for k in _COUNT_KEYS:
            v = values.get(k)
            self.counts[k] += int(v) if v is not None else 0
        if latencies_ms:
            lat = np.clip(np.rint(np.asarray(latencies_ms)), _LAT_MIN_MS, _LAT_MAX_MS)
            np.add.at(self.latency_hist, lat.astype(np.int64) - _LAT_MIN_MS, 1)
        self.n_files += 1

    def _quantile(self, q: float) -> float:
        total = int(self.latency_hist.sum())
        if total == 0:
            return math.nan
        cum = np.cumsum(self.latency_hist)
        # the same rank rule as numpy's default (linear) percentile, to 1 ms
        rank = q * (total - 1)
        lo = int(np.searchsorted(cum, math.floor(rank) + 1))
        hi = int(np.searchsorted(cum, math.ceil(rank) + 1))
        frac = rank - math.floor(rank)
        return float(_LAT_MIN_MS + lo + frac * (hi - lo))

    def metrics(self) -> dict[str, MetricValue]:
        return pooled_metrics(self.counts) | {
            "latency_ms_median": _none(self._quantile(0.5)),
            "latency_ms_p95": _none(self._quantile(0.95)),
            "files": self.n_files,
        }


def _ratio(num: float, den: float) -> float:
    return float(num) / float(den) if den > 0 else math.nan


def _none(value: float) -> float | None:
    return None if not math.isfinite(value) else value


def pooled_metrics(counts: dict[str, int]) -> dict[str, MetricValue]:
    """Sample and touchdown metrics from summed counts (the definitions of
    :class:`rimless.evaluate.ContactMetrics`, pooled: counts summed over files and wheels)."""
    tp, fp = counts["true_positive"], counts["false_positive"]
    tn, fn = counts["true_negative"], counts["false_negative"]
    td_true, td_matched, td_false = (
        counts["touchdowns_true"],
        counts["touchdowns_matched"],
        counts["touchdowns_false"],
    )
    recall = _ratio(tp, tp + fn)
    specificity = _ratio(tn, tn + fp)
    rates = [r for r in (recall, specificity) if not math.isnan(r)]
    return {
        "accuracy": _none(_ratio(tp + tn, tp + fp + tn + fn)),
        "precision": _none(_ratio(tp, tp + fp)),
        "recall": _none(recall),
        "f1": _none(_ratio(2 * tp, 2 * tp + fp + fn)),
        "balanced_accuracy": _none(float(np.mean(rates))) if rates else None,
        "iou": _none(_ratio(tp, tp + fp + fn)),
        "n_samples": tp + fp + tn + fn,
        **{k: counts[k] for k in _COUNT_KEYS},
        "touchdowns_missed": td_true - td_matched,
        "touchdown_recall": _none(_ratio(td_matched, td_true)),
        "false_touchdown_rate": _none(_ratio(td_false, td_true)),
    }


@dataclass(frozen=True, slots=True)
class CampaignResult:
    """What a campaign produced.

    Attributes:
        out_dir: the output directory.
        report_path, csv_path, json_path: the files written.
        n_files, n_ok, n_failed: jobs, analysed, failed.
        failures: (path, error) of each failed file.
        pooled: detector label -> pooled metrics over every scored file and wheel.
        elapsed_s: wall time.
    """

    out_dir: Path
    report_path: Path
    csv_path: Path
    json_path: Path
    n_files: int
    n_ok: int
    n_failed: int
    failures: tuple[tuple[str, str], ...]
    pooled: dict[str, dict[str, MetricValue]]
    elapsed_s: float

    @property
    def exit_code(self) -> int:
        """0 if at least one file was analysed (failures are in the report), 1 if none was."""
        return 0 if self.n_ok > 0 or self.n_files == 0 else 1


class _Atomic:
    """A text file written under a temporary name, renamed into place by :meth:`commit`."""

    def __init__(self, path: Path, *, newline: str | None = None) -> None:
        self.path = path
        fd, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        self.tmp = Path(name)
        self.file: IO[str] = os.fdopen(fd, "w", encoding="utf-8", newline=newline)

    def commit(self) -> None:
        self.file.close()
        os.chmod(self.tmp, 0o644)
        os.replace(self.tmp, self.path)

    def abort(self) -> None:
        self.file.close()
        self.tmp.unlink(missing_ok=True)


def _safe_name(text: str) -> str:
    keep = "".join(c if c.isalnum() or c in "-_." else "_" for c in text)
    return keep[:80] or "file"


def _fmt(v: MetricValue) -> str:
    if v is None:
        return ""
    if isinstance(v, float):
        return f"{v:.6g}"
    return str(v)


def _row_cells(values: Iterable[Any]) -> str:
    from rimless.report import escape

    cells = []
    for v in values:
        if v is None or (isinstance(v, float) and not math.isfinite(v)):
            cells.append("<td>-</td>")
        elif isinstance(v, float):
            cells.append(f"<td>{v:.3f}</td>")
        elif isinstance(v, int):
            cells.append(f"<td>{v}</td>")
        else:
            cells.append(f'<td class="text">{escape(v)}</td>')
    return "<tr>" + "".join(cells) + "</tr>\n"


_FILE_COLUMNS = (
    "file",
    "status",
    "detector",
    "duration, s",
    "f1",
    "balanced accuracy",
    "touchdown recall",
    "false touchdowns / true",
    "latency median, ms",
)


def _wrong_by_kind_html(pooled: dict[str, dict[str, MetricValue]]) -> str:
    # each detector's wrong samples by kind, per cent of its scored samples
    # (rimless.evaluate.error_kind_counts)
    from rimless.evaluate import ERROR_KINDS
    from rimless.report.html import table_html
    from rimless.report.views import MetricTable

    rows = []
    for label, v in pooled.items():
        n = v.get("n_samples")
        total = float(n) if isinstance(n, (int, float)) and n else math.nan
        rows.append(
            (label, *(_none(100.0 * float(v.get(k) or 0) / total) for k in WRONG_BY_KIND_KEYS))
        )
    table = MetricTable(columns=("detector", *ERROR_KINDS), rows=tuple(rows))
    return (
        "<h3>Wrong decisions by kind, per cent of the scored samples</h3>\n"
        '<p class="note">Each run of wrong decisions told by the truth beside it: a late or '
        "early touchdown or liftoff is an edge the current places off the truth's; an air gap "
        "in a stance, a bridged air gap, a missed or false stance is the detector's own.</p>\n"
        + table_html(table, table_id="wrong-by-kind-table")
    )


def _outcome_status(outcome: FileOutcome) -> str:
    """The status column of an outcome's CSV rows, summary rows and JSON entry."""
    if not outcome.ok:
        return "failed"
    return "ok (detector errors)" if outcome.error else "ok"


class _CampaignOutputs:
    """What the campaign streams as its outcomes arrive, and the running sums behind its summary.

    The CSV and the JSON are written under temporary names (:class:`_Atomic`) until
    :meth:`commit`; the per-file rows of the report's summary table go to a temporary file,
    read back by :meth:`summary_rows_chunks`. Alongside: the pooled metrics per detector, one
    F1 row per scored file (the summary's heat map), the failures and the files analysed.
    """

    def __init__(self, csv_path: Path, json_path: Path, labels: list[str]) -> None:
        from rimless import __version__

        self.labels = labels
        self.pooled = {label: _Pooled() for label in labels}
        self.f1_rows: list[np.ndarray] = []
        self.f1_files: list[str] = []
        self.failures: list[tuple[str, str]] = []
        self.n_ok = 0
        with contextlib.ExitStack() as undo:
            # (each temporary file is removed again if a later one cannot be made: none is left
            # behind; once made, close_summary_rows and commit or abort, which run_campaign
            # calls, remove them)
            self.summary_rows = tempfile.TemporaryFile(mode="w+", encoding="utf-8")  # noqa: SIM115
            undo.callback(self.summary_rows.close)
            self.csv = _Atomic(csv_path, newline="")
            undo.callback(self.csv.abort)
            self.json = _Atomic(json_path)
            undo.callback(self.json.abort)
            self._csv_writer = csv.writer(self.csv.file, lineterminator="\n")
            self._csv_writer.writerow(
                ["file", "status", "detector", "method", "online", "wheel", *_CSV_METRICS]
            )
            self.json.file.write(
                f'{{"tool": "rimless", "version": {json.dumps(__version__)}, "files": [\n'
            )
            undo.pop_all()
        self._first_json_entry = True

    def add(self, outcome: FileOutcome) -> None:
        """One outcome's CSV rows, summary rows, pooled sums, F1 row, failure and JSON entry."""
        job = outcome.job
        name = job.display_title
        status = _outcome_status(outcome)
        if outcome.ok:
            self.n_ok += 1
            if outcome.error:
                self.failures.append((job.path, outcome.error))
        else:
            self.failures.append((job.path, outcome.error or "unknown error"))
            self._csv_writer.writerow(
                [job.path, "failed", "", "", "", ""] + [""] * len(_CSV_METRICS)
            )
            self.summary_rows.write(
                _row_cells([name, "failed", None, None, None, None, None, None, None])
            )
        f1 = np.full(len(self.labels), np.nan, dtype=np.float32)
        for rec in outcome.metrics:
            self._csv_writer.writerow(
                [job.path, status, rec.detector, rec.method, int(rec.online), rec.wheel]
                + [_fmt(rec.values.get(k)) for k in _CSV_METRICS]
            )
            if rec.wheel == "all":
                v = rec.values
                self.pooled[rec.detector].add(v, outcome.latencies_ms.get(rec.detector, ()))
                if v.get("f1") is not None:
                    f1[self.labels.index(rec.detector)] = float(v["f1"])  # type: ignore[arg-type]
                self.summary_rows.write(
                    _row_cells(
                        [
                            name,
                            status,
                            rec.detector,
                            outcome.duration_s,
                            v.get("f1"),
                            v.get("balanced_accuracy"),
                            v.get("touchdown_recall"),
                            v.get("false_touchdown_rate"),
                            v.get("latency_ms_median"),
                        ]
                    )
                )
        if outcome.ok and not outcome.metrics:
            self.summary_rows.write(
                _row_cells([name, "no truth", None, outcome.duration_s] + [None] * 5)
            )
        if outcome.metrics:
            self.f1_rows.append(f1)
            self.f1_files.append(f"{job.key} {name}")
        self._write_json_entry(outcome, status)

    def _write_json_entry(self, outcome: FileOutcome, status: str) -> None:
        entry = {
            "file": outcome.job.path,
            "title": outcome.job.display_title,
            "status": status,
            "error": outcome.error,
            "truth": outcome.truth,
            "n_samples": outcome.n_samples,
            "duration_s": outcome.duration_s,
            "elapsed_s": round(outcome.elapsed_s, 4),
            "metrics": [asdict(r) for r in outcome.metrics],
        }
        self.json.file.write(("" if self._first_json_entry else ",\n") + json.dumps(entry))
        self._first_json_entry = False

    def pooled_result(self) -> dict[str, dict[str, MetricValue]]:
        """Detector label -> its pooled metrics, for the detectors that scored a file."""
        return {k: p.metrics() for k, p in self.pooled.items() if p.n_files}

    def finish_json(self, pooled: dict[str, dict[str, MetricValue]], elapsed: float) -> None:
        """The JSON's tail: the pooled metrics, the failures and the elapsed time."""
        failures_json = json.dumps([{"file": f, "error": e} for f, e in self.failures])
        self.json.file.write(
            f'\n],\n"pooled": {json.dumps(pooled)},\n'
            f'"failures": {failures_json},\n"elapsed_s": {elapsed:.3f}}}\n'
        )

    def summary_rows_chunks(self) -> Iterator[str]:
        """The summary rows written so far, read back in chunks (rewinds now, reads lazily)."""
        self.summary_rows.seek(0)
        return self._read_summary_rows()

    def _read_summary_rows(self) -> Iterator[str]:
        while chunk := self.summary_rows.read(1 << 20):
            yield chunk

    def commit(self) -> None:
        """The CSV and the JSON into place under their names."""
        self.csv.commit()
        self.json.commit()

    def abort(self) -> None:
        """The CSV's and the JSON's temporary files removed."""
        self.csv.abort()
        self.json.abort()

    def close_summary_rows(self) -> None:
        """The summary rows' temporary file closed (and so removed)."""
        self.summary_rows.close()


def _add_report_section(report: ReportWriter, outcome: FileOutcome) -> None:
    """The outcome's section of the report (a failed file's: its error)."""
    from rimless.report import failed_section

    if outcome.ok:
        report.add_section(outcome.section_html)
    else:
        job = outcome.job
        report.add_section(
            failed_section(job.key, job.display_title, job.path, outcome.error or "")
        )


def _write_pngs(out: Path, outcome: FileOutcome) -> None:
    """The outcome's PNGs (if any) under ``out/png/<key>_<title>/``."""
    if outcome.pngs:
        png_dir = out / "png" / f"{outcome.job.key}_{_safe_name(outcome.job.display_title)}"
        png_dir.mkdir(parents=True, exist_ok=True)
        for png_name, data in outcome.pngs:
            _write_bytes(png_dir / png_name, data)


def _summary_parts(
    *,
    n_files: int,
    n_ok: int,
    labels: Sequence[str],
    elapsed: float,
    pooled: dict[str, dict[str, MetricValue]],
    f1_files: list[str],
    f1_rows: list[np.ndarray],
    failures: Sequence[tuple[str, str]],
) -> list[str]:
    """The summary's HTML up to the per-file table's body: the counts, the pooled tables and
    figures (or a note that nothing was scored), the failures and the per-file table's head."""
    from rimless.report import (
        escape,
        figure_block,
        file_heatmap_figure,
        metrics_bar_figure,
        table_html,
    )
    from rimless.report.views import MetricTable

    parts: list[str] = []
    parts.append(
        f'<p class="note">{n_files} file(s): {n_ok} analysed, '
        f'<span class="{"bad" if n_files - n_ok else "ok"}">{n_files - n_ok} failed</span>; '
        f"detectors: {escape(', '.join(labels))}; analysis took {elapsed:.1f} s.</p>\n"
    )
    if pooled:
        cols = ("detector", "files", *TABLE_METRICS)
        table = MetricTable(
            columns=cols,
            rows=tuple((k, *(v.get(c) for c in cols[1:])) for k, v in pooled.items()),
        )
        parts.append("<h3>Pooled over all files and wheels</h3>\n")
        parts.append(table_html(table, table_id="pooled-table"))
        parts.append(_wrong_by_kind_html(pooled))
        parts.append(figure_block("fig-summary-bars", metrics_bar_figure(pooled)))
        if f1_rows and len(f1_rows) <= 2000:
            parts.append(
                figure_block(
                    "fig-summary-heatmap",
                    file_heatmap_figure(f1_files, labels, np.vstack(f1_rows)),
                )
            )
    else:
        parts.append('<p class="note">No file had ground truth or labels: no metrics.</p>')
    if failures:
        parts.append(f"<h3>Failures ({len(failures)})</h3>\n")
        parts.append(
            table_html(
                MetricTable(("file", "error"), tuple((f, e) for f, e in failures)),
                table_id="failures-table",
            )
        )
    parts.append("<h3>Per file</h3>\n")
    head = "".join(f"<th>{escape(c)}</th>" for c in _FILE_COLUMNS)
    parts.append(
        f'<table class="rl sortable" id="files-table"><thead><tr>{head}</tr></thead><tbody>\n'
    )
    return parts


def _summary_html(parts: Iterable[str], rows: Iterable[str]) -> Iterator[str]:
    """The summary streamed: ``parts``, then the per-file table's rows, then its end."""
    yield from parts
    yield from rows
    yield "</tbody></table>\n"


def run_campaign(
    jobs: Sequence[FileJob],
    out_dir: str | os.PathLike[str],
    *,
    config: AnalyzeConfig | None = None,
    n_jobs: int = 1,
    scheduler: str | None = None,
    force: bool = False,
    progress: bool = False,
    title: str = "rimless campaign report",
    appendices: Sequence[tuple[str, str, str]] = (),
    options: dict[str, Any] | None = None,
    on_outcome: Callable[[FileOutcome], None] | None = None,
) -> CampaignResult:
    """Analyse every job and write the report, CSV, JSON (and PNGs) to ``out_dir``.

    Args:
        jobs: from :func:`make_jobs`.
        out_dir: the output directory (created).
        config: what to run (default :class:`AnalyzeConfig`).
        n_jobs: worker processes (1: in this process).
        scheduler: a Dask scheduler address; the workers must reach the files.
        force: replace existing outputs.
        progress: show a progress bar (rich, on stderr).
        title: the report's title.
        appendices: extra report sections ``(id, title, html)`` (e.g. model validation).
        options: shown in the report's "options" appendix (e.g. the command line).
        on_outcome: called with each outcome as it arrives (e.g. to print failures).
    """
    from rimless import __version__
    from rimless.report import ReportWriter

    cfg = config or AnalyzeConfig()
    start = time.perf_counter()
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise RimlessError(f"{out}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    report_path, csv_path, json_path = out / REPORT_NAME, out / CSV_NAME, out / JSON_NAME
    for p in (report_path, csv_path, json_path):
        if p.exists() and not force:
            raise OutputExistsError(f"{p}: exists (use --force to replace it)")
    labels = [s.label for s in cfg.detectors]
    outputs = _CampaignOutputs(csv_path, json_path, labels)
    bar = None
    try:
        # (inside the try: if the bar or the report cannot be made, the CSV's and the JSON's
        # temporary files are removed)
        bar = _progress(len(jobs)) if progress else None
        report = ReportWriter(report_path, title=title, force=force)
        with report:
            for outcome in iter_outcomes(jobs, cfg, n_jobs=n_jobs, scheduler=scheduler):
                _add_report_section(report, outcome)
                outputs.add(outcome)
                _write_pngs(out, outcome)
                if on_outcome is not None:
                    on_outcome(outcome)
                if bar is not None:
                    bar.advance(ok=outcome.ok)
            result_pooled = outputs.pooled_result()
            elapsed = time.perf_counter() - start
            outputs.finish_json(result_pooled, elapsed)
            parts = _summary_parts(
                n_files=len(jobs),
                n_ok=outputs.n_ok,
                labels=labels,
                elapsed=elapsed,
                pooled=result_pooled,
                f1_files=outputs.f1_files,
                f1_rows=outputs.f1_rows,
                failures=outputs.failures,
            )
            summary = _summary_html(parts, outputs.summary_rows_chunks())
            meta = {
                "rimless": __version__,
                "files": str(len(jobs)),
                "generated": time.strftime("%Y-%m-%d %H:%M:%S"),
            }
            apps = [*appendices, ("options", "Options", _options_html(cfg, options))]
            report.close(summary_html=summary, appendices=apps, meta=meta)
        outputs.commit()
    except BaseException:
        outputs.abort()
        raise
    finally:
        outputs.close_summary_rows()
        if bar is not None:
            bar.stop()
    return CampaignResult(
        out_dir=out,
        report_path=report_path,
        csv_path=csv_path,
        json_path=json_path,
        n_files=len(jobs),
        n_ok=outputs.n_ok,
        n_failed=len(jobs) - outputs.n_ok,
        failures=tuple(outputs.failures),
        pooled=result_pooled,
        elapsed_s=time.perf_counter() - start,
    )


def _write_bytes(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def _options_html(config: AnalyzeConfig, options: dict[str, Any] | None) -> str:
    from rimless.report import escape

    data = {"config": asdict(config), **(options or {})}
    buf = io.StringIO()
    json.dump(data, buf, indent=2, default=str)
    return f"<pre>{escape(buf.getvalue())}</pre>\n"


class _Bar:
    def __init__(self, total: int) -> None:
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self.failed = 0
        self.progress = Progress(
            TextColumn("[bold]analyse"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("{task.fields[failed]} failed"),
            TimeElapsedColumn(),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self.task = self.progress.add_task("files", total=total, failed=0)
        self.progress.start()

    def advance(self, *, ok: bool) -> None:
        if not ok:
            self.failed += 1
        self.progress.update(self.task, advance=1, failed=self.failed)

    def stop(self) -> None:
        self.progress.stop()


def _progress(total: int) -> _Bar:
    return _Bar(total)
