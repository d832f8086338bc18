"""Interactive figures (plotly) of the report, built from the plain views of :mod:`.views`.

Each builder returns a :class:`plotly.graph_objects.Figure` with no template (the HTML page
applies one shared template) and traces reduced for display by :mod:`.decimate`, stored as
float32: a report of hundreds of recordings stays small enough to open.

The per-wheel view combines, on one shared time axis, what the thesis spreads over several
figures: the raw and filtered current with the expected I_f and I_c (fig. 5.4, 5.7, 5.9,
5.12), each detector's contacts with the truth (fig. 5.6, 5.7), and the error timeline
(fig. 5.8, 5.10, 5.11).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rimless._typing import ArrayLike, BoolArray
from rimless.report.decimate import minmax_decimate, step_changes
from rimless.report.views import ModelValidationView, WheelView

__all__ = [
    "DETECTOR_COLOURS",
    "file_heatmap_figure",
    "metrics_bar_figure",
    "model_validation_figures",
    "wheel_figure",
]

DETECTOR_COLOURS = (
    "#1f77b4",
    "#d62728",
    "#2ca02c",
    "#9467bd",
    "#ff7f0e",
    "#8c564b",
    "#e377c2",
    "#17becf",
)
_RAW = "#f4a6c6"  # the thesis draws the raw current in pink behind the filtered one (fig. 5.4)
_FILTERED = "#c2185b"
_TRUTH = "#222222"
_MAX_SHADES = 60


def _go() -> Any:
    import plotly.graph_objects as go

    return go


def _f32(x: ArrayLike) -> np.ndarray:
    return np.asarray(x, dtype=np.float32)


def _line(
    t: ArrayLike,
    y: ArrayLike,
    *,
    name: str,
    colour: str,
    max_points: int,
    step: bool = False,
    offset: float = 0.0,
    width: float = 1.5,
    visible: bool | str = True,
    legendgroup: str | None = None,
    showlegend: bool = True,
    dash: str | None = None,
) -> Any:
    if step:
        tt, yy = step_changes(t, y)
        if tt.size > max_points:  # chattering: exact steps would be too many to draw
            tt, yy = minmax_decimate(t, y, max_points=max_points)
    else:
        tt, yy = minmax_decimate(t, y, max_points=max_points)
    line: dict[str, Any] = {"color": colour, "width": width}
    if step:
        line["shape"] = "hv"
    if dash:
        line["dash"] = dash
    return _go().Scatter(
        x=_f32(tt),
        y=_f32(yy + offset),
        name=name,
        mode="lines",
        line=line,
        visible=visible,
        legendgroup=legendgroup,
        showlegend=showlegend,
        hoverinfo="x+y+name",
    )


def _runs(mask: BoolArray) -> list[tuple[int, int]]:
    """Start and end (inclusive) indices of the runs of True in ``mask``."""
    m = np.concatenate(([False], np.asarray(mask, dtype=bool), [False]))
    d = np.diff(m.astype(np.int8))
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def wheel_figure(view: WheelView, *, max_points: int = 2000) -> Any:
    """One wheel of one recording: currents, contacts and errors on a shared time axis.

    Row 1: raw current (pink), filtered current, and each detector's expected I_f (dashed)
    and I_c (dotted); detectors after the first are hidden until clicked in the legend.
    Row 2: the truth and each detector's contacts, one band each (thesis fig. 5.6, 5.7); where
    a detector's decisions are a prior (``DetectorView.learning``: ours' warm-up), its band
    is shaded in its colour.
    Row 3: each detector's error, one band each: up is a false contact, down a missed one
    (thesis fig. 5.8). Unobservable stretches (drive off) are shaded grey.
    """
    from plotly.subplots import make_subplots

    t = np.asarray(view.time_s, dtype=np.float64)
    has_errors = any(d.error is not None for d in view.detectors)
    rows = 3 if has_errors else 2
    heights = [0.5, 0.3, 0.2] if has_errors else [0.6, 0.4]
    titles = ["current", "contact", "error"][:rows]
    fig = make_subplots(
        rows=rows,
        cols=1,
        shared_xaxes=True,
        vertical_spacing=0.04,
        row_heights=heights,
        subplot_titles=titles,
    )
    fig.add_trace(
        _line(t, view.current_a, name="raw current", colour=_RAW, max_points=max_points, width=1),
        row=1,
        col=1,
    )
    filtered_drawn = False
    for k, det in enumerate(view.detectors):
        colour = DETECTOR_COLOURS[k % len(DETECTOR_COLOURS)]
        visible: bool | str = True if k == 0 else "legendonly"
        group = det.label
        if det.filtered_current_a is not None and not filtered_drawn:
            fig.add_trace(
                _line(
                    t,
                    det.filtered_current_a,
                    name=f"filtered ({det.label})",
                    colour=_FILTERED,
                    max_points=max_points,
                ),
                row=1,
                col=1,
            )
            filtered_drawn = True
        for expected, symbol, dash in (
            (det.free_current_a, "I_f", "dash"),
            (det.contact_current_a, "I_c", "dot"),
        ):
            if expected is None:
                continue
            fig.add_trace(
                _line(
                    t,
                    expected,
                    name=f"{symbol} {det.label}",
                    colour=colour,
                    max_points=max_points,
                    dash=dash,
                    visible=visible,
                    legendgroup=group,
                ),
                row=1,
                col=1,
            )
    # Contacts: one band of height 1 per line, 1.5 apart, truth on top.
    bands: list[tuple[str, ArrayLike, str, BoolArray | None]] = []
    if view.truth is not None:
        bands.append(("truth", view.truth, _TRUTH, None))
    for k, det in enumerate(view.detectors):
        colour = DETECTOR_COLOURS[k % len(DETECTOR_COLOURS)]
        bands.append((det.label, det.contact, colour, det.learning))
    tickvals, ticktext = [], []
    for j, (label, values, colour, learning) in enumerate(bands):
        offset = 1.5 * (len(bands) - 1 - j)
        fig.add_trace(
            _line(
                t,
                values,
                name=f"contact {label}",
                colour=colour,
                max_points=max_points,
                step=True,
                offset=offset,
                legendgroup=label,
                showlegend=False,
            ),
            row=2,
            col=1,
        )
        tickvals.append(offset + 0.5)
        ticktext.append(label)
        if learning is not None and len(t):
            for lo, hi in _runs(np.asarray(learning, dtype=bool))[:_MAX_SHADES]:
                fig.add_shape(
                    type="rect",
                    x0=float(t[lo]),
                    x1=float(t[hi]),
                    y0=offset - 0.15,
                    y1=offset + 1.15,
                    fillcolor=colour,
                    opacity=0.15,
                    line_width=0,
                    row=2,
                    col=1,
                )
    fig.update_yaxes(tickvals=tickvals, ticktext=ticktext, row=2, col=1, showgrid=False)
    if has_errors:
        err = [(d.label, d.error) for d in view.detectors if d.error is not None]
        tickvals, ticktext = [], []
        for j, (label, values) in enumerate(err):
            offset = 3.0 * (len(err) - 1 - j)
            fig.add_trace(
                _line(
                    t,
                    np.asarray(values, dtype=np.float64),
                    name=f"error {label}",
                    colour="#d62728",
                    max_points=max_points,
                    step=True,
                    offset=offset,
                    showlegend=False,
                ),
                row=3,
                col=1,
            )
            tickvals.append(offset)
            ticktext.append(label)
        fig.update_yaxes(tickvals=tickvals, ticktext=ticktext, row=3, col=1, showgrid=False)
    if view.observable is not None and len(t):
        runs = _runs(~np.asarray(view.observable, dtype=bool))[:_MAX_SHADES]
        for lo, hi in runs:
            fig.add_vrect(
                x0=float(t[lo]), x1=float(t[hi]), fillcolor="#bbbbbb", opacity=0.25, line_width=0
            )
    fig.update_yaxes(title_text="A", row=1, col=1)
    fig.update_xaxes(title_text="time, s", row=rows, col=1)
    fig.update_layout(
        title={"text": f"wheel {view.wheel_id}", "x": 0.01},
        height=560 if has_errors else 460,
        margin={"l": 60, "r": 20, "t": 50, "b": 40},
        legend={"orientation": "h", "y": -0.12},
        hovermode="x",
    )
    return fig


def metrics_bar_figure(
    scores: Mapping[str, Mapping[str, float | None]],
    *,
    metrics: Sequence[str] = ("f1", "balanced_accuracy", "iou", "touchdown_recall"),
    title: str = "pooled over all files and wheels",
) -> Any:
    """Grouped bars: one group per metric, one bar per detector."""
    go = _go()
    fig = go.Figure()
    for k, (label, values) in enumerate(scores.items()):
        ys = [values.get(m) for m in metrics]
        fig.add_trace(
            go.Bar(
                x=list(metrics),
                y=[np.nan if v is None else float(v) for v in ys],
                name=label,
                marker_color=DETECTOR_COLOURS[k % len(DETECTOR_COLOURS)],
            )
        )
    fig.update_layout(
        barmode="group",
        title={"text": title, "x": 0.01},
        yaxis={"range": [0, 1]},
        height=380,
        margin={"l": 50, "r": 20, "t": 50, "b": 40},
    )
    return fig


def file_heatmap_figure(
    files: Sequence[str],
    detectors: Sequence[str],
    values: ArrayLike,
    *,
    metric: str = "f1",
) -> Any:
    """A files x detectors heat map of one metric (NaN: no truth or the file failed)."""
    go = _go()
    z = np.asarray(values, dtype=np.float64).reshape(len(files), len(detectors))
    fig = go.Figure(
        go.Heatmap(
            z=_f32(z),
            x=list(detectors),
            y=list(files),
            zmin=0,
            zmax=1,
            colorscale="Viridis",
            colorbar={"title": {"text": metric}},
            hoverongaps=False,
        )
    )
    fig.update_layout(
        title={"text": f"{metric} per file", "x": 0.01},
        height=min(2400, 160 + 18 * len(files)),
        margin={"l": 200, "r": 20, "t": 50, "b": 40},
        yaxis={"autorange": "reversed"},
    )
    return fig


def model_validation_figures(
    view: ModelValidationView, *, max_points: int = 4000
) -> list[tuple[str, Any]]:
    """The thesis's validation figures 5.1a, 5.1b, 5.2a, 5.2b and 5.3 for one model variant."""
    from plotly.subplots import make_subplots

    out: list[tuple[str, Any]] = []
    v = view.variant
    mp = max_points
    c = DETECTOR_COLOURS

    t = view.constant_time_s
    fig = make_subplots(specs=[[{"secondary_y": True}]])
    fig.add_trace(
        _line(t, view.constant_gravity_torque_nm, name="M_g", colour=c[0], max_points=mp),
        secondary_y=False,
    )
    fig.add_trace(
        _line(t, view.constant_velocity_rad_s, name="ω_W", colour=c[2], max_points=mp),
        secondary_y=True,
    )
    fig.update_yaxes(title_text="gravity torque at the wheel, N m", secondary_y=False)
    fig.update_yaxes(title_text="wheel speed, rad/s", secondary_y=True)
    fig.update_xaxes(title_text="time, s")
    out.append((f"Fig. 5.1a: gravity torque at constant wheel speed ({v})", fig))

    t = view.sine_time_s
    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    fig.add_trace(
        _line(t, view.sine_free_torque_nm, name="M_des,f", colour=c[0], max_points=mp), 1, 1
    )
    fig.add_trace(
        _line(t, view.sine_contact_torque_nm, name="M_des,c", colour=c[1], max_points=mp), 1, 1
    )
    fig.add_trace(
        _line(t, view.sine_acceleration_rad_s2, name="α_W", colour=c[3], max_points=mp), 2, 1
    )
    fig.add_trace(_line(t, view.sine_velocity_rad_s, name="ω_W", colour=c[2], max_points=mp), 2, 1)
    fig.add_trace(_line(t, view.sine_angle_rad, name="φ_W", colour=c[4], max_points=mp), 2, 1)
    fig.update_yaxes(title_text="motor torque, N m", row=1, col=1)
    fig.update_yaxes(title_text="rad/s², rad/s, rad", row=2, col=1)
    fig.update_xaxes(title_text="time, s", row=2, col=1)
    out.append((f"Fig. 5.1b: free-wheel and contact torque, sine acceleration ({v})", fig))

    fig = make_subplots(rows=2, cols=1, shared_xaxes=True, vertical_spacing=0.08)
    fig.add_trace(
        _line(t, view.sine_free_torque_nm, name="M_des,f", colour=c[0], max_points=mp), 1, 1
    )
    fig.add_trace(
        _line(t, view.sine_contact_torque_nm, name="M_des,c", colour=c[1], max_points=mp), 1, 1
    )
    fig.add_trace(
        _line(t, view.sine_free_current_a, name="I_f", colour=c[0], max_points=mp, dash="dash"),
        2,
        1,
    )
    fig.add_trace(
        _line(t, view.sine_contact_current_a, name="I_c", colour=c[1], max_points=mp, dash="dash"),
        2,
        1,
    )
    fig.update_yaxes(title_text="motor torque, N m", row=1, col=1)
    fig.update_yaxes(title_text="current, A", row=2, col=1)
    fig.update_xaxes(title_text="time, s", row=2, col=1)
    out.append((f"Fig. 5.2a: torques and currents, free wheel and contact ({v})", fig))

    t = view.random_time_s
    fig = _go().Figure()
    fig.add_trace(
        _line(t, view.random_free_current_a, name="I_f", colour=c[0], max_points=mp, dash="dash")
    )
    fig.add_trace(
        _line(t, view.random_contact_current_a, name="I_c", colour=c[1], max_points=mp, dash="dot")
    )
    fig.add_trace(
        _line(t, view.random_current_a, name="semi-random I_M,r", colour=c[2], max_points=mp)
    )
    fig.update_yaxes(title_text="current, A")
    fig.update_xaxes(title_text="time, s")
    out.append((f"Fig. 5.2b: semi-random motor current ({v})", fig))

    names = list(view.random_detections)
    if names:
        fig = make_subplots(
            rows=len(names), cols=1, shared_xaxes=True, vertical_spacing=0.08, subplot_titles=names
        )
        for k, name in enumerate(names, start=1):
            fig.add_trace(
                _line(
                    t,
                    view.random_current_a,
                    name="I_M,r",
                    colour=c[2],
                    max_points=mp,
                    showlegend=k == 1,
                ),
                k,
                1,
            )
            if name == "static" and view.static_bounds_a is not None:
                for bound, label in zip(view.static_bounds_a, ("b_l", "b_u"), strict=True):
                    fig.add_hline(
                        y=bound,
                        line_dash="dash",
                        line_color=c[1],
                        annotation_text=label,
                        row=k,
                        col=1,
                    )
            else:
                for values, label, colour, dash in (
                    (view.random_free_current_a, "I_f", c[0], "dash"),
                    (view.random_contact_current_a, "I_c", c[1], "dot"),
                ):
                    fig.add_trace(
                        _line(
                            t,
                            values,
                            name=label,
                            colour=colour,
                            max_points=mp,
                            dash=dash,
                            showlegend=False,
                        ),
                        k,
                        1,
                    )
            fig.add_trace(
                _line(
                    t,
                    view.random_detections[name],
                    name=f"C ({name})",
                    colour=c[3],
                    max_points=mp,
                    step=True,
                ),
                k,
                1,
            )
        fig.update_xaxes(title_text="time, s", row=len(names), col=1)
        out.append((f"Fig. 5.3: thesis detectors on the semi-random current ({v})", fig))
    heights = [420, 560, 560, 420, 280 * max(1, len(names))]
    for (_, f), height in zip(out, heights, strict=False):
        f.update_layout(height=height, margin={"t": 50, "b": 40})
    return out
