"""The HTML report: self-contained, one plotly library, figures as JSON, opened in Chromium."""

from __future__ import annotations

import dataclasses
import json
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rimless.errors import OutputExistsError

# test helpers beside this file (pytest runs with --import-mode=importlib)
from tests.report._chromium import PageLoad, chromium, parse_plots

__all__ = ["chromium"]  # the fixture, imported for pytest
from rimless.report import (
    DetectorView,
    MetricTable,
    RecordingView,
    ReportWriter,
    WheelView,
    figure_block,
    figure_png,
    metrics_bar_figure,
    recording_section,
    table_html,
    wheel_figure,
)


def _wheel(wheel_id: str, n: int = 3000, *, seed: int = 0) -> WheelView:
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=np.float64) / 100.0
    truth = (np.sin(3 * t) > 0).astype(float)
    dets = []
    for k, label in enumerate(("ours (offline)", "static (offline)")):
        contact = (np.sin(3 * t + 0.2 * k) > 0).astype(float)
        dets.append(
            DetectorView(
                label=label,
                contact=contact,
                error=contact - truth,
                free_current_a=np.full(n, 0.1),
                contact_current_a=0.3 * np.sin(3 * t),
                filtered_current_a=0.3 * np.sin(3 * t),
            )
        )
    enabled = np.ones(n, dtype=bool)
    enabled[:100] = False
    return WheelView(
        wheel_id=wheel_id,
        time_s=t,
        current_a=0.3 * np.sin(3 * t) + 0.05 * rng.standard_normal(n),
        detectors=tuple(dets),
        truth=truth,
        observable=enabled,
    )


def _write_report(path: Path, *, n_sections: int = 2) -> Path:
    with ReportWriter(path, title="test report") as writer:
        for k in range(n_sections):
            view = RecordingView(
                key=f"{k:05d}",
                title=f"run_{k}.h5 </script><b>x</b>",
                source=f"/data/run_{k}.h5",
                wheels=(_wheel("01", seed=k), _wheel("02", seed=k + 10)),
                metrics=MetricTable(("detector", "f1"), (("ours (offline)", 0.9),)),
                notes=("truth: ground truth",),
            )
            writer.add_section(recording_section(view, max_points=800))
        summary = table_html(
            MetricTable(("detector", "f1"), (("ours (offline)", 0.9), ("static", None))),
            table_id="pooled-table",
        ) + figure_block(
            "fig-bars", metrics_bar_figure({"ours": {"f1": 0.9}, "static": {"f1": 0.4}})
        )
        return writer.close(
            summary_html=summary, appendices=[("params", "Parameters", "<pre>x</pre>")]
        )


def test_page_is_self_contained(tmp_path: Path) -> None:
    page = _write_report(tmp_path / "r.html").read_text(encoding="utf-8")
    # the plotly library is inlined exactly once; nothing is loaded from anywhere
    assert len(re.findall(r'<script type="text/javascript">', page)) == 1
    assert page.count("plotly.js v") >= 1
    assert not re.search(r"<script[^>]*\ssrc=", page)
    assert not re.search(r"<link[^>]*href=\"https?:", page)
    # every figure is a JSON block next to its div, without a per-figure template
    ids = re.findall(r'<div class="rl-plot" data-fig="([^"]+)"></div>', page)
    assert len(ids) == 2 * 2 + 1
    for fig_id in ids:
        m = re.search(rf'<script type="application/json" id="{fig_id}">(.*?)</script>', page, re.S)
        assert m is not None
        spec = json.loads(m.group(1))
        assert "template" not in spec["layout"]
        assert spec["data"]
    # a title with markup cannot break out of the page
    assert "<b>x</b>" not in page
    assert "&lt;/script&gt;" in page


def test_refuses_to_overwrite(tmp_path: Path) -> None:
    path = tmp_path / "r.html"
    path.write_text("old")
    with pytest.raises(OutputExistsError, match=r"r\.html"):
        ReportWriter(path, title="t")
    assert path.read_text() == "old"


def test_failed_write_leaves_nothing(tmp_path: Path) -> None:
    path = tmp_path / "r.html"

    def write() -> None:
        with ReportWriter(path, title="t") as writer:
            writer.add_section("<p>x</p>")
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError):
        write()
    assert not path.exists()
    assert list(tmp_path.iterdir()) == []


def test_wheel_figure_is_decimated_and_complete() -> None:
    view = _wheel("03", n=60_000)
    fig = wheel_figure(view, max_points=1000)
    names = [t.name for t in fig.data]
    assert "raw current" in names
    assert any(n.startswith("I_f") for n in names)
    assert any(n.startswith("I_c") for n in names)
    assert "contact truth" in names
    assert sum(n.startswith("error ") for n in names) == 2
    for trace in fig.data:
        assert len(trace.x) <= 1000
    # the unobservable start is shaded, in each of the three rows
    assert len(fig.layout.shapes) == 3


def test_wheel_figure_shades_a_detectors_warm_up_in_its_band() -> None:
    view = _wheel("04", n=3000)
    learning = np.zeros(3000, dtype=bool)
    learning[200:450] = True
    learning[2000:2100] = True
    first = dataclasses.replace(view.detectors[0], learning=learning)
    fig = wheel_figure(dataclasses.replace(view, detectors=(first, *view.detectors[1:])))
    shaded = [s for s in fig.layout.shapes if s.yref == "y2"]
    # two runs, in the first detector's band (second of three: truth on top, 1.5 apart)
    assert sorted((s.x0, s.x1) for s in shaded) == [(2.0, 4.49), (20.0, 20.99)]
    assert all(s.y0 < 1.5 < s.y1 for s in shaded)
    assert len(fig.layout.shapes) == 3 + 2


def test_png_renders(tmp_path: Path) -> None:
    data = figure_png(wheel_figure(_wheel("01", n=500)))
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    import matplotlib.image as mpimg

    path = tmp_path / "w.png"
    path.write_bytes(data)
    img = mpimg.imread(path)
    assert img.shape[0] > 500
    assert img.shape[1] > 1000
    assert float(img[..., :3].std()) > 0.05  # not blank


def test_png_shades_a_warm_up_within_its_band(tmp_path: Path) -> None:
    """The PNG draws a detector's learning span where the interactive figure does: inside its
    contact band, over the span's time only."""
    import matplotlib.image as mpimg

    view = _wheel("05", n=1000)
    learning = np.zeros(1000, dtype=bool)
    learning[200:500] = True
    first = dataclasses.replace(view.detectors[0], learning=learning)
    images: list[np.ndarray] = []
    for v in (view, dataclasses.replace(view, detectors=(first, *view.detectors[1:]))):
        path = tmp_path / f"w{len(images)}.png"
        path.write_bytes(figure_png(wheel_figure(v)))
        images.append(mpimg.imread(path)[..., :3])
    changed = np.argwhere(np.abs(images[1] - images[0]).max(axis=2) > 0.02)
    assert changed.size
    rows, cols = changed[:, 0], changed[:, 1]
    height, width = images[0].shape[:2]
    # within the contact row (the middle of the three), and over 2-5 s of the 0-10 s axis
    assert rows.min() > 0.3 * height
    assert rows.max() < 0.8 * height
    assert cols.min() > 0.2 * width
    assert cols.max() < 0.6 * width


@pytest.mark.browser
def test_report_renders_in_chromium(tmp_path: Path, chromium: Callable[[Path], PageLoad]) -> None:
    path = _write_report(tmp_path / "r.html")
    load = chromium(path)
    assert load.console == []
    plots = parse_plots(load.dom)
    assert len(plots.plots) == 5
    assert all(p["svg"] for p in plots.plots), plots.plots
    assert "pooled-table" in plots.tables
    assert 'data-rimless-ready="1"' in load.dom
    import matplotlib.image as mpimg

    img = mpimg.imread(load.screenshot)[..., :3]
    assert float(img.std()) > 0.05
    colours = np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0)
    assert len(colours) > 50
