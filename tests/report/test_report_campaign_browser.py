"""A real campaign report (every detector, model-validation appendix) in headless Chromium."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rimless.analyze import make_jobs, model_validation_html, run_campaign
from rimless.io import write_recording

# test helpers (pytest runs with --import-mode=importlib)
from tests.analyze._cheap import cheap_recording
from tests.report._chromium import PageLoad, chromium, parse_plots

__all__ = ["chromium"]  # the fixture, imported for pytest


@pytest.mark.browser
def test_campaign_report_renders(tmp_path: Path, chromium: Callable[[Path], PageLoad]) -> None:
    paths = []
    for k in range(2):
        p = tmp_path / f"run_{k}.h5"
        write_recording(p, cheap_recording(400, motors=("01", "02"), seed=k))
        paths.append(p)
    bad = tmp_path / "broken.h5"
    bad.write_bytes(b"not hdf5")
    result = run_campaign(
        make_jobs([*paths, bad]),
        tmp_path / "out",
        appendices=[("mv", "Model validation", model_validation_html(variant="physical"))],
    )
    assert result.n_ok == 2
    load = chromium(result.report_path)
    assert load.console == []
    plots = parse_plots(load.dom)
    # 2 files x 2 wheels, the summary's bars and heat map, 5 model-validation figures
    assert len(plots.plots) == 4 + 2 + 5
    assert all(p["svg"] for p in plots.plots), [p for p in plots.plots if not p["svg"]]
    assert {"pooled-table", "files-table", "failures-table"} <= plots.tables
    import matplotlib.image as mpimg

    img = mpimg.imread(load.screenshot)[..., :3]
    assert float(img.std()) > 0.05
    assert len(np.unique((img.reshape(-1, 3) * 255).astype(np.uint8), axis=0)) > 50
