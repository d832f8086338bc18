"""The `analyze`, `validate-model` and `demo` commands end to end."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from rimless.analyze import read_labels, write_labels
from rimless.cli.main import main
from rimless.io import write_recording
from tests.analyze._cheap import cheap_recording


def test_analyze_with_labels(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = cheap_recording(300, motors=("01", "02"), truth=False)
    write_recording(tmp_path / "run_1.h5", rec)
    # labels at 60 fps, as a video tool would write them: all contact on 01, none on 02
    t = np.arange(0, 3.0, 1 / 60)
    write_labels(
        tmp_path / "run_1.labels.csv",
        time_s=t,
        contact={"01": np.ones(t.size), "02": np.zeros(t.size)},
        comment="from video",
    )
    assert read_labels(tmp_path / "run_1.labels.csv").contact["02"].sum() == 0
    code = main(
        [
            "analyze",
            str(tmp_path / "*.h5"),
            "-o",
            str(tmp_path / "out"),
            "--labels",
            str(tmp_path),
            "--jobs",
            "1",
        ]
    )
    out = capsys.readouterr().out
    assert code == 0
    assert "report:" in out
    assert "ours (offline)" in out
    data = json.loads((tmp_path / "out" / "metrics.json").read_text())
    assert data["files"][0]["truth"].startswith("labels: ")
    with (tmp_path / "out" / "metrics.csv").open() as f:
        rows = [r for r in csv.DictReader(f) if r["wheel"] == "02"]
    # wheel 02 is never in contact: no true positives for any detector
    assert rows
    assert {r["true_positive"] for r in rows} == {"0"}
    # a second run refuses to overwrite
    assert main(["analyze", str(tmp_path / "run_1.h5"), "-o", str(tmp_path / "out")]) == 2


def test_analyze_bad_labels_is_one_line_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_recording(tmp_path / "a.h5", cheap_recording())
    (tmp_path / "a.labels.csv").write_text("time_s,01\n0.0,2\n")
    code = main(
        [
            "analyze",
            str(tmp_path / "a.h5"),
            "-o",
            str(tmp_path / "o"),
            "--jobs",
            "1",
            "--labels",
            str(tmp_path / "a.labels.csv"),
        ]
    )
    # the file fails (reported in the summary), so all files failed: exit 1
    assert code == 1
    out = capsys.readouterr().out
    assert "a.labels.csv: line 2: column '01': expected 0 or 1" in out


def test_validate_model(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["validate-model", "-o", str(tmp_path), "--variant", "thesis"])
    assert code == 0
    page = (tmp_path / "model-validation.html").read_text()
    for fig in ("5.1a", "5.1b", "5.2a", "5.2b", "5.3"):
        assert f"Fig. {fig}" in page
    assert len(list(tmp_path.glob("fig_*_thesis.png"))) == 5
    assert "report:" in capsys.readouterr().out


@pytest.mark.slow
def test_demo(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["demo", "--out", str(tmp_path / "demo")])
    out = capsys.readouterr().out
    assert code == 0
    assert "4/4 files analysed" in out
    assert f"report: {tmp_path / 'demo' / 'report.html'}" in out
    assert len(list((tmp_path / "demo" / "recordings").glob("*.h5"))) == 4
    page = (tmp_path / "demo" / "report.html").read_text()
    assert page.count('<details class="rec"') == 4
    assert "Model validation" in page
    assert main(["demo", "--out", str(tmp_path / "demo")]) == 2  # exists, no --force
