"""Report appendices (parameters, model validation) and the summary table on the terminal."""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TextIO

from rimless.analyze.campaign import CampaignResult
from rimless.errors import OutputExistsError

__all__ = [
    "model_validation_html",
    "params_html",
    "print_summary",
    "write_model_validation",
]

_COLUMNS = (
    ("accuracy", "accuracy"),
    ("f1", "F1"),
    ("balanced_accuracy", "bal. acc."),
    ("precision", "precision"),
    ("recall", "recall"),
    ("touchdown_recall", "TD recall"),
    ("false_touchdown_rate", "false TD / true"),
    ("latency_ms_median", "latency ms"),
)


def params_html(params_paths: Sequence[str | None]) -> str:
    """The parameter sets used, as TOML (with their sources)."""
    import tomli_w

    from rimless.params import load_params, params_to_mapping
    from rimless.report import escape

    parts = []
    for path in dict.fromkeys(params_paths):
        params = load_params(path)
        text = tomli_w.dumps(params_to_mapping(params))
        parts.append(f"<h3>{escape(params.source)}</h3><pre>{escape(text)}</pre>\n")
    return "".join(parts)


def model_validation_html(*, variant: str, params_path: str | None = None, key: str = "mv") -> str:
    """The figures 5.1-5.3 of the validation program as report HTML."""
    from rimless.analyze.validation import model_validation
    from rimless.params import load_params
    from rimless.report import figure_block, model_validation_figures

    view = model_validation(load_params(params_path), variant=variant)
    blocks = [
        figure_block(f"fig-{key}-{k}", fig, title=title)
        for k, (title, fig) in enumerate(model_validation_figures(view))
    ]
    note = (
        '<p class="note">The thesis\'s validation program (sect. 4.1.1): constant speed '
        "2 rad/s and a sine acceleration (1 Hz, 1 rad/s²), integrated from a touchdown; the "
        "semi-random current (I_f or I_c times U[0,1], held 0.5 + U[0,0.5] s) and both thesis "
        f"detectors on it. Model variant: <b>{variant}</b>.</p>\n"
    )
    return note + "".join(blocks)


def write_model_validation(
    out_dir: str | os.PathLike[str],
    *,
    variants: Sequence[str],
    params_path: str | None = None,
    png: bool = True,
    force: bool = False,
) -> Path:
    """``rimless validate-model``: a report of fig. 5.1-5.3 per variant (and PNGs)."""
    from rimless import __version__
    from rimless.analyze.validation import model_validation
    from rimless.params import load_params
    from rimless.report import ReportWriter, figure_block, figure_png, model_validation_figures

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "model-validation.html"
    params = load_params(params_path)
    pngs: list[tuple[Path, bytes]] = []
    with ReportWriter(path, title="rimless model validation", force=force) as writer:
        parts = []
        for variant in variants:
            view = model_validation(params, variant=variant)
            parts.append(f"<h3>variant: {variant}</h3>\n")
            for k, (title, fig) in enumerate(model_validation_figures(view)):
                parts.append(figure_block(f"fig-{variant}-{k}", fig, title=title))
                if png:
                    fig.update_layout(title={"text": title})
                    name = title.split(":")[0].replace("Fig. ", "fig_").replace(".", "_")
                    pngs.append((out / f"{name}_{variant}.png", figure_png(fig)))
        for p, _ in pngs:
            if p.exists() and not force:
                raise OutputExistsError(f"{p}: exists (use --force to replace it)")
        writer.close(
            summary_html="".join(parts),
            appendices=[("parameters", "Parameters", params_html([params_path]))],
            meta={"rimless": __version__, "parameters": params.source},
        )
    for p, data in pngs:
        tmp = p.with_name(f".{p.name}.tmp")
        tmp.write_bytes(data)
        os.replace(tmp, p)
    return path


def print_summary(result: CampaignResult, *, file: TextIO | None = None) -> None:
    """The pooled metrics per detector, failures and the report's path, as a rich table."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    console = Console(file=file or sys.stdout, width=120)
    table = Table(title=f"{result.n_ok}/{result.n_files} files analysed", title_justify="left")
    table.add_column("detector")
    for _, head in _COLUMNS:
        table.add_column(head, justify="right")
    for label, values in result.pooled.items():
        cells = []
        for key, _ in _COLUMNS:
            v = values.get(key)
            cells.append("-" if v is None else (f"{v:.0f}" if "latency" in key else f"{v:.3f}"))
        table.add_row(label, *cells)
    if result.pooled:
        console.print(table)
    else:
        console.print(
            f"{result.n_ok}/{result.n_files} files analysed; no truth, no metrics", soft_wrap=True
        )
    for path, error in result.failures:
        console.print(
            f"[red]failed[/red] {escape(path)}: {escape(error)}",
            markup=True,
            highlight=False,
            soft_wrap=True,
        )
    console.print(f"report: {result.report_path}", highlight=False, soft_wrap=True, markup=False)
