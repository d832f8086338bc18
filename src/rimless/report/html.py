"""The self-contained HTML report: plotly.js embedded once, figures as JSON, lazy rendering.

Layout of a report (``docs/report.md``):

- a header (title, tool version, when), a navigation bar and a "render all plots" button;
- the summary (tables and figures across files and detectors);
- one collapsible section per recording (its metrics table and one figure per wheel);
- appendices (model validation, parameters, options).

Every figure is stored as plotly JSON in a ``<script type="application/json">`` element next to
an empty ``<div class="rl-plot">``; a small script draws a figure only when its div scrolls into
view (its section must be open), so a report of hundreds of recordings opens at once. Opening
the page with ``?render=all`` (or ``#render=all``) opens every section and draws every figure
(used by the browser test and for printing). The plotly library is read from the installed
``plotly`` package and inlined once: the report needs no network.

:class:`ReportWriter` streams: recording sections go to a temporary file as they arrive and
are copied into the final page in chunks, so writing a report never holds more than one
section in memory. The page appears under its name only when complete (temp file + rename).
"""

from __future__ import annotations

import html
import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import TracebackType
from typing import Any

from rimless.errors import OutputExistsError, RimlessError
from rimless.report.figures import wheel_figure
from rimless.report.views import MetricTable, RecordingView

__all__ = [
    "ReportWriter",
    "escape",
    "failed_section",
    "figure_block",
    "figure_json",
    "recording_section",
    "table_html",
]

_CSS = """
body{font-family:system-ui,-apple-system,'Segoe UI',Roboto,sans-serif;margin:0;color:#222;
background:#fafafa}
header{background:#263238;color:#fff;padding:14px 24px}
header h1{margin:0;font-size:22px}header .meta{font-size:13px;opacity:.8;margin-top:4px}
nav{position:sticky;top:0;background:#eceff1;padding:6px 24px;z-index:10;font-size:14px;
border-bottom:1px solid #cfd8dc}
nav a{margin-right:14px;color:#1565c0;text-decoration:none}
nav button{float:right;font-size:13px}
main{padding:0 24px 40px}
h2{margin-top:28px;border-bottom:2px solid #cfd8dc;padding-bottom:4px}
table.rl{border-collapse:collapse;font-size:13px;margin:8px 0 16px;background:#fff}
table.rl th,table.rl td{border:1px solid #cfd8dc;padding:3px 8px;text-align:right}
table.rl th{background:#eceff1;position:sticky;top:33px}
table.rl.sortable th{cursor:pointer}
table.rl td:first-child,table.rl th:first-child{text-align:left}
table.rl td.text{text-align:left}
details.rec{background:#fff;border:1px solid #cfd8dc;border-radius:4px;margin:6px 0;
padding:4px 10px}
details.rec>summary{cursor:pointer;font-weight:600;padding:4px 0}
.bad{color:#b71c1c}.ok{color:#1b5e20}.note{font-size:13px;color:#555;margin:4px 0}
.rl-plot{min-height:120px;margin:8px 0}
.figure-title{font-weight:600;margin-top:14px}
pre{background:#fff;border:1px solid #cfd8dc;padding:8px;overflow:auto;font-size:12px}
"""

_SCRIPT = """
(function(){
  var T = JSON.parse(document.getElementById('rimless-template').textContent);
  var CFG = {responsive: true, displaylogo: false};
  function render(div){
    if (div.dataset.done) return;
    div.dataset.done = '1';
    var spec = JSON.parse(document.getElementById(div.dataset.fig).textContent);
    var layout = spec.layout || {};
    layout.template = T;
    Plotly.newPlot(div, spec.data, layout, CFG);
  }
  function renderAll(){
    document.querySelectorAll('details.rec').forEach(function(d){ d.open = true; });
    document.querySelectorAll('.rl-plot').forEach(render);
  }
  var all = /[?&#]render=all/.test(location.search + location.hash);
  if (all || !('IntersectionObserver' in window)) {
    renderAll();
  } else {
    var io = new IntersectionObserver(function(entries){
      entries.forEach(function(e){
        if (e.isIntersecting) { io.unobserve(e.target); render(e.target); }
      });
    }, {rootMargin: '400px'});
    document.querySelectorAll('.rl-plot').forEach(function(d){ io.observe(d); });
  }
  var button = document.getElementById('render-all');
  if (button) button.addEventListener('click', renderAll);
  document.querySelectorAll('table.sortable').forEach(function(table){
    table.querySelectorAll('th').forEach(function(th, col){
      th.addEventListener('click', function(){
        var body = table.tBodies[0];
        var rows = Array.prototype.slice.call(body.rows);
        var asc = th.dataset.asc !== '1';
        th.dataset.asc = asc ? '1' : '0';
        rows.sort(function(a, b){
          var x = a.cells[col].textContent, y = b.cells[col].textContent;
          var nx = parseFloat(x), ny = parseFloat(y);
          var c = (isNaN(nx) || isNaN(ny)) ? x.localeCompare(y) : nx - ny;
          return asc ? c : -c;
        });
        rows.forEach(function(r){ body.appendChild(r); });
      });
    });
  });
  document.body.dataset.rimlessReady = '1';
})();
"""


def escape(text: object) -> str:
    """``text`` as HTML-escaped text."""
    return html.escape(str(text), quote=True)


def _script_json(text: str) -> str:
    # JSON inside <script>: "</" would end the element; "<\\/" is the same JSON string.
    return text.replace("</", "<\\/")


def figure_json(fig: Any) -> str:
    """The figure as plotly JSON, without a template (the page applies one shared template)."""
    import plotly.io as pio

    fig.update_layout(template=None)
    spec = json.loads(pio.to_json(fig, validate=False, pretty=False))
    spec.get("layout", {}).pop("template", None)
    return json.dumps(spec, separators=(",", ":"))


def figure_block(fig_id: str, fig: Any, *, title: str | None = None) -> str:
    """An empty plot div plus the figure's JSON; the page script draws it when visible."""
    head = f'<div class="figure-title">{escape(title)}</div>' if title else ""
    fid = escape(fig_id)
    return (
        f'{head}<div class="rl-plot" data-fig="{fid}"></div>'
        f'<script type="application/json" id="{fid}">{_script_json(figure_json(fig))}</script>\n'
    )


def _cell(value: object) -> str:
    if value is None:
        return '<td class="text">-</td>'
    if isinstance(value, bool):
        return f'<td class="text">{"yes" if value else "no"}</td>'
    if isinstance(value, float):
        return "<td>-</td>" if value != value else f"<td>{value:.3f}</td>"
    if isinstance(value, int):
        return f"<td>{value}</td>"
    return f'<td class="text">{escape(value)}</td>'


def table_html(table: MetricTable, *, table_id: str | None = None, sortable: bool = True) -> str:
    """A metrics table (floats to 3 decimals, None and NaN as "-"); sortable by column."""
    cls = "rl sortable" if sortable else "rl"
    ident = f' id="{escape(table_id)}"' if table_id else ""
    head = "".join(f"<th>{escape(c)}</th>" for c in table.columns)
    body = "".join("<tr>" + "".join(_cell(v) for v in row) + "</tr>\n" for row in table.rows)
    return (
        f'<table class="{cls}"{ident}><thead><tr>{head}</tr></thead>\n'
        f"<tbody>\n{body}</tbody></table>\n"
    )


def recording_section(view: RecordingView, *, max_points: int = 2000, status: str = "") -> str:
    """One recording's collapsible section: notes, metrics table, one figure per wheel."""
    parts = [
        f'<details class="rec" id="rec-{escape(view.key)}">',
        f"<summary>{escape(view.title)} {status}</summary>",
        f'<div class="note">{escape(view.source)}</div>',
    ]
    parts.extend(f'<div class="note">{escape(n)}</div>' for n in view.notes)
    if view.attrs:
        attrs = ", ".join(f"{k}={v}" for k, v in sorted(view.attrs.items()))
        parts.append(
            f'<details class="note"><summary>attributes</summary>{escape(attrs)}</details>'
        )
    if view.metrics is not None:
        parts.append(table_html(view.metrics, sortable=True))
    for wheel in view.wheels:
        fig = wheel_figure(wheel, max_points=max_points)
        parts.append(figure_block(f"fig-{view.key}-{wheel.wheel_id}", fig))
    parts.append("</details>\n")
    return "\n".join(parts)


def failed_section(key: str, title: str, source: str, error: str) -> str:
    """The section of a recording that could not be analysed: its error message."""
    return (
        f'<details class="rec" id="rec-{escape(key)}" open>'
        f'<summary>{escape(title)} <span class="bad">failed</span></summary>'
        f'<div class="note">{escape(source)}</div><pre class="bad">{escape(error)}</pre>'
        "</details>\n"
    )


def _template_json() -> str:
    import plotly.io as pio

    template = pio.templates["plotly_white"].to_plotly_json()
    return json.dumps(template, separators=(",", ":"))


def _plotly_js() -> str:
    from plotly.offline import get_plotlyjs

    return str(get_plotlyjs())


class ReportWriter:
    """Streams a report to ``path``: sections first (to a temp file), the page at :meth:`close`.

    Use as a context manager; on an exception nothing appears at ``path``.

    Args:
        path: the report's file name.
        title: the page title.
        force: replace an existing file.
    """

    def __init__(self, path: str | os.PathLike[str], *, title: str, force: bool = False) -> None:
        self.path = Path(path)
        self.title = title
        if self.path.exists() and not force:
            raise OutputExistsError(f"{self.path}: exists (use --force to replace it)")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._body = tempfile.TemporaryFile(mode="w+", encoding="utf-8")  # noqa: SIM115
        self._closed = False
        self.n_sections = 0

    def __enter__(self) -> ReportWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._body.close()

    def add_section(self, fragment: str) -> None:
        """Append one recording's section (HTML from :func:`recording_section`)."""
        if self._closed:
            raise RimlessError(f"{self.path}: report already written")
        self._body.write(fragment)
        self.n_sections += 1

    def close(
        self,
        *,
        summary_html: str | Iterable[str],
        appendices: Iterable[tuple[str, str, str]] = (),
        meta: Mapping[str, str] | None = None,
    ) -> Path:
        """Write the page: header, summary, the sections, then ``(id, title, html)`` appendices.

        ``summary_html`` may be an iterable of chunks (streamed, e.g. a long table).

        Returns the report's path.
        """
        if self._closed:
            raise RimlessError(f"{self.path}: report already written")
        self._closed = True
        appendices = list(appendices)
        meta_line = " · ".join(f"{escape(k)}: {escape(v)}" for k, v in (meta or {}).items())
        nav = ['<a href="#summary">summary</a>', '<a href="#recordings">recordings</a>']
        nav += [f'<a href="#{escape(i)}">{escape(t)}</a>' for i, t, _ in appendices]
        fd, tmp_name = tempfile.mkstemp(
            dir=self.path.parent, prefix=f".{self.path.name}.", suffix=".tmp"
        )
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as out:
                out.write(
                    '<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">\n'
                    '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
                    f"<title>{escape(self.title)}</title>\n<style>{_CSS}</style>\n"
                )
                # The one place the plotly library enters the page (offline, no CDN).
                out.write('<script type="text/javascript">')
                out.write(_plotly_js())
                out.write("</script>\n")
                out.write(
                    '<script type="application/json" id="rimless-template">'
                    f"{_script_json(_template_json())}</script>\n</head>\n<body>\n"
                )
                out.write(
                    f"<header><h1>{escape(self.title)}</h1>"
                    f'<div class="meta">{meta_line}</div></header>\n'
                    f"<nav>{''.join(nav)}"
                    '<button id="render-all" type="button">render all plots</button></nav>\n'
                    '<main>\n<section id="summary"><h2>Summary</h2>\n'
                )
                if isinstance(summary_html, str):
                    out.write(summary_html)
                else:
                    for chunk in summary_html:
                        out.write(chunk)
                out.write(
                    f'</section>\n<section id="recordings"><h2>Recordings '
                    f"({self.n_sections})</h2>\n"
                )
                self._body.flush()
                self._body.seek(0)
                shutil.copyfileobj(self._body, out, length=1 << 20)
                out.write("</section>\n")
                for ident, title, body in appendices:
                    out.write(
                        f'<section id="{escape(ident)}"><h2>{escape(title)}</h2>\n'
                        f"{body}</section>\n"
                    )
                out.write(f"</main>\n<script>{_SCRIPT}</script>\n</body></html>\n")
            os.chmod(tmp_name, 0o644)
            os.replace(tmp_name, self.path)
        except BaseException:
            Path(tmp_name).unlink(missing_ok=True)
            raise
        finally:
            self._body.close()
        return self.path
