"""PNG (matplotlib, Agg backend) of the report's figures, for papers.

:func:`figure_png` draws a plotly figure of :mod:`rimless.report.figures` with matplotlib, so
the PNG shows exactly what the interactive view shows: line traces (steps, dashes), bars, heat
maps, stacked subplots and secondary y axes, band tick labels, shaded spans (whole-height and
within a band) and horizontal lines. Traces hidden until clicked in the legend
(``visible="legendonly"``) are left out. Never opens a window: the Agg canvas renders to bytes.
"""

from __future__ import annotations

import io
from typing import Any

import numpy as np

__all__ = ["figure_png"]

_DASH = {"dash": "--", "dot": ":", "dashdot": "-."}


def _axis_name(ref: str, kind: str) -> str:
    """Plotly's trace axis reference ("y2") as its layout key ("yaxis2")."""
    return f"{kind}axis{ref[1:]}"


def _values(v: Any) -> np.ndarray:
    if v is None:
        return np.array([])
    return np.asarray(v, dtype=np.float64)


def figure_png(fig: Any, *, width_in: float = 10.0, dpi: int = 150) -> bytes:
    """Render a plotly figure with matplotlib (Agg) and return PNG bytes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Rectangle

    layout = fig.layout
    height_px = layout.height or 450
    width_px = layout.width or 1000
    mfig = Figure(figsize=(width_in, width_in * height_px / width_px), dpi=dpi)
    FigureCanvasAgg(mfig)
    axes: dict[str, Any] = {}
    y_refs = sorted({(t.yaxis or "y") for t in fig.data}, key=lambda r: int(r[1:] or 1))
    primary = [r for r in y_refs if not layout[_axis_name(r, "y")].overlaying]
    for ref in primary:
        dom = layout[_axis_name(ref, "y")].domain or (0.0, 1.0)
        bottom = 0.08 + 0.84 * dom[0]
        top = 0.08 + 0.84 * dom[1]
        axes[ref] = mfig.add_axes((0.14, bottom, 0.78, max(0.02, top - bottom - 0.02)))
    for ref in y_refs:
        if ref in axes:
            continue
        base = str(layout[_axis_name(ref, "y")].overlaying)
        axes[ref] = axes[base].twinx() if base in axes else mfig.add_subplot()
    bottom_ax = (
        min((r for r in primary), key=lambda r: (layout[_axis_name(r, "y")].domain or (0, 1))[0])
        if primary
        else None
    )
    for trace in fig.data:
        ref = trace.yaxis or "y"
        ax = axes[ref]
        if trace.visible == "legendonly" or trace.visible is False:
            continue
        kind = trace.type
        if kind == "scatter":
            x, y = _values(trace.x), _values(trace.y)
            line = trace.line
            style = {
                "color": line.color or None,
                "linewidth": (line.width or 1.5) * 0.8,
                "linestyle": _DASH.get(line.dash or "", "-"),
                "label": trace.name if trace.showlegend is not False else None,
            }
            if line.shape == "hv":
                ax.step(x, y, where="post", **style)
            else:
                ax.plot(x, y, **style)
        elif kind == "bar":
            names = list(trace.x)
            groups = [t for t in fig.data if t.type == "bar"]
            k = groups.index(trace)
            w = 0.8 / len(groups)
            pos = np.arange(len(names)) + (k - (len(groups) - 1) / 2) * w
            ax.bar(pos, _values(trace.y), width=w, label=trace.name, color=trace.marker.color)
            ax.set_xticks(np.arange(len(names)), names)
        elif kind == "heatmap":
            z = _values(trace.z)
            im = ax.imshow(z, aspect="auto", vmin=trace.zmin, vmax=trace.zmax, cmap="viridis")
            ax.set_xticks(np.arange(len(trace.x)), list(trace.x), rotation=30)
            ax.set_yticks(np.arange(len(trace.y)), list(trace.y), fontsize=6)
            mfig.colorbar(im, ax=ax)
    for ref, ax in axes.items():
        yax = layout[_axis_name(ref, "y")]
        if yax.tickvals is not None and yax.ticktext is not None:
            ax.set_yticks(list(yax.tickvals), list(yax.ticktext), fontsize=7)
        if yax.title and yax.title.text:
            ax.set_ylabel(yax.title.text, fontsize=8)
        if yax.range is not None:
            ax.set_ylim(*yax.range)
        ax.tick_params(labelsize=7)
        if ref in primary and ref != bottom_ax:
            ax.tick_params(labelbottom=False)
    if bottom_ax is not None:
        xax = layout[_axis_name(fig.data[0].xaxis or "x", "x")] if fig.data else None
        for trace in fig.data:
            if (trace.yaxis or "y") == bottom_ax:
                xax = layout[_axis_name(trace.xaxis or "x", "x")]
                break
        if xax is not None and xax.title and xax.title.text:
            axes[bottom_ax].set_xlabel(xax.title.text, fontsize=8)
    for shape in layout.shapes or ():
        if shape.type == "rect" and shape.yref and str(shape.yref).endswith("domain"):
            span_ax = axes.get(str(shape.yref).split()[0])
            if span_ax is not None:
                span_ax.axvspan(shape.x0, shape.x1, color="#bbbbbb", alpha=0.25, lw=0)
        elif shape.type == "rect" and shape.yref in axes:
            # a rectangle in data coordinates (a detector's learning span in its contact band)
            axes[shape.yref].add_patch(
                Rectangle(
                    (shape.x0, shape.y0),
                    shape.x1 - shape.x0,
                    shape.y1 - shape.y0,
                    color=shape.fillcolor or "#bbbbbb",
                    alpha=0.25 if shape.opacity is None else shape.opacity,
                    lw=0,
                )
            )
        elif shape.type == "line" and shape.y0 == shape.y1:
            ref = "y" + str(shape.yref or "y")[1:].replace(" domain", "")
            target = axes.get(ref if ref != "y" else "y", next(iter(axes.values()), None))
            if target is not None:
                target.axhline(shape.y0, color=shape.line.color, linestyle="--", lw=0.8)
    if primary:
        top_ref = max(primary, key=lambda r: (layout[_axis_name(r, "y")].domain or (0, 1))[1])
        top_ax = axes[top_ref]
        handles, labels = [], []
        for ax in axes.values():
            h, lab = ax.get_legend_handles_labels()
            handles += h
            labels += lab
        if handles:
            top_ax.legend(handles, labels, fontsize=6, loc="upper right", ncol=2)
    title = layout.title.text if layout.title else None
    if title:
        mfig.suptitle(title, fontsize=10)
    buf = io.BytesIO()
    mfig.savefig(buf, format="png")
    return buf.getvalue()
