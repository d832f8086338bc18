"""Campaigns: every file processed, failures isolated, memory bounded, Dask path."""

from __future__ import annotations

import csv
import json
import tracemalloc
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from rimless.analyze import (
    WRONG_BY_KIND_KEYS,
    AnalyzeConfig,
    CampaignResult,
    DetectorSpec,
    FileJob,
    analyze_file,
    expand_inputs,
    make_jobs,
    run_campaign,
)
from rimless.errors import OutputExistsError, RimlessError

# test helpers beside this file (pytest runs with --import-mode=importlib)
from tests.analyze._cheap import make_recordings

__all__ = ["make_recordings"]  # the fixture, imported for pytest

CHEAP = AnalyzeConfig(detectors=(DetectorSpec("static"),), max_points=200)


def _traced(jobs: list[FileJob], out: Path) -> tuple[CampaignResult, int]:
    """The campaign's result and the parent's peak traced memory above its start, bytes."""
    tracemalloc.start()
    try:
        base, _ = tracemalloc.get_traced_memory()
        result = run_campaign(jobs, out, config=CHEAP, n_jobs=2)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    return result, peak - base


@pytest.mark.slow
def test_200_files_with_a_corrupt_one_and_bounded_memory(
    tmp_path: Path, make_recordings: Callable[..., list[Path]]
) -> None:
    paths = make_recordings(200)
    bad = paths[0].parent / "run_0100_corrupt.h5"
    bad.write_bytes(b"this is not an HDF5 file" * 10)
    jobs = make_jobs(expand_inputs([str(paths[0].parent / "*.h5")]))
    assert len(jobs) == 201
    # warm up (first imports of plotly etc. in this process), then measure 40 and 201 files
    run_campaign(jobs[:1], tmp_path / "warm", config=CHEAP)
    small, peak_small = _traced(jobs[:40], tmp_path / "m40")
    assert small.n_ok == 40
    result, peak_large = _traced(jobs, tmp_path / "out")
    assert result.n_files == 201
    assert result.n_ok == 200
    assert result.n_failed == 1
    assert [f for f, _ in result.failures] == [str(bad)]
    assert "run_0100_corrupt.h5" in result.failures[0][1]
    assert result.exit_code == 0
    # every file has its rows in the CSV, in order; the corrupt one is marked failed
    with result.csv_path.open() as f:
        rows = list(csv.DictReader(f))
    files = list(dict.fromkeys(r["file"] for r in rows))
    assert files == [j.path for j in jobs]
    assert {r["status"] for r in rows if r["file"] == str(bad)} == {"failed"}
    data = json.loads(result.json_path.read_text())
    assert len(data["files"]) == 201
    assert data["pooled"]["static (offline)"]["files"] == 200
    page = result.report_path.read_text()
    assert page.count('<details class="rec"') == 201
    assert "not an HDF5 file" not in page or "failed" in page

    # memory: the parent's peak does not grow with the number of files
    section = len(analyze_file(jobs[1], CHEAP).section_html)
    per_file = (peak_large - peak_small) / 161
    assert per_file < 2048, (peak_small, peak_large, section)
    assert per_file < section / 5  # keeping sections (or recordings) around would fail this


def test_pooled_counts_equal_sum_of_files(
    tmp_path: Path, make_recordings: Callable[..., list[Path]]
) -> None:
    paths = make_recordings(3)
    result = run_campaign(make_jobs(paths), tmp_path / "out", config=CHEAP, n_jobs=1)
    data = json.loads(result.json_path.read_text())
    tp = sum(
        m["values"]["true_positive"]
        for f in data["files"]
        for m in f["metrics"]
        if m["wheel"] == "all"
    )
    pooled = result.pooled["static (offline)"]
    assert pooled["true_positive"] == tp
    counts = [int(pooled[k] or 0) for k in ("true_positive", "false_positive", "false_negative")]
    assert pooled["iou"] == pytest.approx(counts[0] / sum(counts))
    # the wrong samples by kind add up to the false ones, in the CSV and the report too
    wrong = sum(int(pooled[k] or 0) for k in WRONG_BY_KIND_KEYS)
    assert wrong == int(pooled["false_positive"] or 0) + int(pooled["false_negative"] or 0)
    with result.csv_path.open() as f:
        rows = list(csv.DictReader(f))
    assert all(k in rows[0] for k in WRONG_BY_KIND_KEYS)
    assert 'id="wrong-by-kind-table"' in result.report_path.read_text()


def test_a_failing_detector_is_reported_and_the_others_scored(
    tmp_path: Path,
    make_recordings: Callable[..., list[Path]],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A file on which one detector raises is analysed with the others: its rows say "ok
    (detector errors)", the failure is listed with the detector's label, the run exits 0."""
    import rimless.detect

    real_detect = rimless.detect.detect

    def detect(recording: object, *, method: str, **kwargs: object) -> object:
        if method == "calculated":
            raise RimlessError("the calculated detector broke")
        return real_detect(recording, method=method, **kwargs)  # type: ignore[arg-type]

    monkeypatch.setattr(rimless.detect, "detect", detect)
    config = AnalyzeConfig(
        detectors=(DetectorSpec("static"), DetectorSpec("calculated")), max_points=200
    )
    paths = make_recordings(2)
    result = run_campaign(make_jobs(paths), tmp_path / "out", config=config, n_jobs=1)
    assert (result.n_ok, result.n_failed, result.exit_code) == (2, 0, 0)
    assert [f for f, _ in result.failures] == [str(p) for p in paths]
    assert all("calculated (offline)" in e and "broke" in e for _, e in result.failures)
    with result.csv_path.open() as f:
        rows = list(csv.DictReader(f))
    assert {r["status"] for r in rows} == {"ok (detector errors)"}
    assert {r["detector"] for r in rows} == {"static (offline)"}
    data = json.loads(result.json_path.read_text())
    assert [f["status"] for f in data["files"]] == ["ok (detector errors)"] * 2
    assert [f["file"] for f in data["failures"]] == [str(p) for p in paths]
    assert list(result.pooled) == ["static (offline)"]
    assert "Failures (2)" in result.report_path.read_text()


def test_a_campaign_that_cannot_start_leaves_no_temporary_file(
    tmp_path: Path,
    make_recordings: Callable[..., list[Path]],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Outputs are written atomically: where the report or the JSON cannot be opened, the
    error reaches the caller and the output directory holds no temporary file."""
    import rimless.analyze.campaign as campaign
    import rimless.report

    jobs = make_jobs(make_recordings(1))

    def no_report(*args: object, **kwargs: object) -> None:
        raise OSError("no room for the report")

    with monkeypatch.context() as patch:
        patch.setattr(rimless.report, "ReportWriter", no_report)
        with pytest.raises(OSError, match="no room for the report"):
            run_campaign(jobs, tmp_path / "a", config=CHEAP, progress=True)
    assert sorted(p.name for p in (tmp_path / "a").iterdir()) == []

    atomic = campaign._Atomic

    def no_json(path: Path, **kwargs: object) -> object:
        if path.suffix == ".json":
            raise OSError("no room for the JSON")
        return atomic(path, **kwargs)  # type: ignore[arg-type]

    with monkeypatch.context() as patch:
        patch.setattr(campaign, "_Atomic", no_json)
        with pytest.raises(OSError, match="no room for the JSON"):
            run_campaign(jobs, tmp_path / "b", config=CHEAP)
    assert sorted(p.name for p in (tmp_path / "b").iterdir()) == []


def test_all_failing_exits_non_zero_and_refuses_overwrite(tmp_path: Path) -> None:
    bad = tmp_path / "a.h5"
    bad.write_bytes(b"garbage")
    result = run_campaign(make_jobs([bad]), tmp_path / "out", config=CHEAP)
    assert result.n_ok == 0
    assert result.exit_code == 1
    with pytest.raises(OutputExistsError, match=r"report\.html"):
        run_campaign(make_jobs([bad]), tmp_path / "out", config=CHEAP)
    run_campaign(make_jobs([bad]), tmp_path / "out", config=CHEAP, force=True)


def test_a_detector_given_twice_is_an_error() -> None:
    """Each detector run is reported, pooled and written under its label: two runs of one
    label would be merged, so the config refuses them."""
    with pytest.raises(RimlessError, match=r"ours \(online\) given more than once"):
        AnalyzeConfig(detectors=(DetectorSpec("ours", online=True),) * 2)
    AnalyzeConfig(detectors=(DetectorSpec("ours", online=True), DetectorSpec("ours")))


def test_unmatched_pattern_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(RimlessError, match="matches nothing"):
        expand_inputs([str(tmp_path / "*.h5")])


def test_png_outputs(tmp_path: Path, make_recordings: Callable[..., list[Path]]) -> None:
    paths = make_recordings(1)
    cfg = AnalyzeConfig(detectors=(DetectorSpec("static"),), png=True)
    result = run_campaign(make_jobs(paths), tmp_path / "out", config=cfg)
    pngs = list((tmp_path / "out" / "png").rglob("*.png"))
    assert [p.name for p in pngs] == ["wheel_01.png"]
    assert pngs[0].read_bytes()[:4] == b"\x89PNG"
    assert result.n_ok == 1


@pytest.mark.slow
def test_dask_local_cluster_matches_process_pool(
    tmp_path: Path, make_recordings: Callable[..., list[Path]]
) -> None:
    distributed = pytest.importorskip("distributed")
    paths = make_recordings(4)
    jobs = make_jobs(paths)
    local = run_campaign(jobs, tmp_path / "local", config=CHEAP, n_jobs=1)
    # no warning filter: nothing of distributed's may escape (pytest: filterwarnings=error)
    with distributed.LocalCluster(
        n_workers=1, processes=False, threads_per_worker=1, dashboard_address=None
    ) as cluster:
        remote = run_campaign(
            jobs, tmp_path / "dask", config=CHEAP, scheduler=cluster.scheduler_address
        )
    assert remote.n_ok == 4
    assert remote.pooled == local.pooled
    a = np.loadtxt(local.csv_path, delimiter=",", skiprows=1, usecols=(9,), dtype=str)
    b = np.loadtxt(remote.csv_path, delimiter=",", skiprows=1, usecols=(9,), dtype=str)
    np.testing.assert_array_equal(a, b)


def test_report_shades_ours_warm_up_in_its_contact_band() -> None:
    """A wheel's figure shades the stretch where ours publishes its warm-up's prior (its
    ``DetectionTraces.layer``), in ours' contact band only; the Static band has none."""
    import re

    from rimless.analyze import analyze_recording
    from rimless.sim import simulate

    rec = simulate("rover-tripod", speed_rad_s=1.0, duration_s=5.0, seed=1)
    cfg = AnalyzeConfig(
        detectors=(DetectorSpec("ours", online=True), DetectorSpec("static")), max_points=200
    )
    out = analyze_recording(rec, FileJob(0, "tripod.h5"), cfg)
    assert out.ok
    figures = [
        json.loads(blob.replace("<\\/", "</"))
        for blob in re.findall(
            r'<script type="application/json" id="[^"]*">(.*?)</script>',
            out.section_html,
            flags=re.S,
        )
    ]
    wheels = [
        f for f in figures if f["layout"].get("title", {}).get("text", "").startswith("wheel")
    ]
    assert len(wheels) == len(rec.motor_ids)
    for fig, m in zip(wheels, rec.motor_ids, strict=True):
        shaded = [s for s in fig["layout"].get("shapes", []) if s.get("yref") == "y2"]
        assert shaded  # the first spoke period turned is the warm-up
        enabled = rec.motors[m].enabled
        assert enabled is not None
        # (from the drive's enable on: before it, the start state is held)
        assert shaded[0]["x0"] == pytest.approx(rec.time_s[np.argmax(enabled)])
        # ours' band is the second from the top (truth 3.0, ours 1.5, static 0)
        assert all(s["y0"] < 1.5 + 0.5 < s["y1"] for s in shaded)


def test_report_notes_a_long_gap_in_the_time_stamps() -> None:
    import dataclasses

    from rimless.analyze import analyze_recording
    from rimless.detect.synthetic import synthetic_recording

    rec = synthetic_recording(gait="tripod", duration_s=3.0, seed=2)
    cfg = AnalyzeConfig(detectors=(DetectorSpec("static"),), max_points=200)
    plain = analyze_recording(rec, FileJob(0, "plain.h5"), cfg)
    assert "time step(s) longer than" not in plain.section_html
    time_s = rec.time_s.copy()
    time_s[150:] += 0.4
    gapped = analyze_recording(dataclasses.replace(rec, time_s=time_s), FileJob(1, "gap.h5"), cfg)
    assert "1 time step(s) longer than 0.1 s (the longest 0.41 s" in gapped.section_html
