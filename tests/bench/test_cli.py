"""``rimless bench``: the JSON has the keys, --quick runs the pipeline on tiny inputs."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rimless.bench import SECTIONS, quality, run_bench, scaling, throughput
from rimless.bench.onboard import PASSES
from rimless.cli.main import main


@pytest.fixture
def tiny(monkeypatch: pytest.MonkeyPatch) -> None:
    """Shrink the quick run to seconds: the pipeline is the same, the inputs tiny."""
    monkeypatch.setattr(quality, "QUICK_RUNS", 1)
    monkeypatch.setattr(quality, "QUICK_DURATION_S", 4.0)
    monkeypatch.setattr(quality, "QUICK_GENERALIZATION_RUNS", 1)
    monkeypatch.setattr(scaling, "QUICK_LENGTHS_S", (30.0, 60.0))
    monkeypatch.setattr(scaling, "CHUNK_SAMPLES", 2_000)
    monkeypatch.setattr(throughput, "QUICK_STEPS", 8_000)
    monkeypatch.setattr(throughput, "QUICK_LOOP_STEPS", 300)
    monkeypatch.setattr(throughput, "_SLOW", {"ours": {True: 1_000, False: 1_000}})


@pytest.mark.slow
@pytest.mark.usefixtures("tiny")
def test_bench_quick_json_has_the_keys(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "bench.json"
    code = main(
        ["bench", "--quick", "--json", str(out), "--only", "quality", "--only", "throughput"]
    )
    assert code == 0
    data = json.loads(out.read_text("utf-8"))
    assert data["throughput"]["status"] == "measured"
    assert data["throughput"]["samples_per_s"] > 0
    assert data["throughput"]["speedup_vs_loop"] > 0
    detectors = data["quality"]["detectors"]
    assert set(detectors) == {
        f"{m}/{mode}" for m in ("ours", "static", "calculated") for mode in ("offline", "online")
    }
    for metrics in detectors.values():
        for key in ("accuracy", "f1", "touchdown_recall", "latency_ms_median"):
            assert key in metrics
        assert set(metrics["by_gain"]) == {"1", "0.1"}
        assert 0.0 <= metrics["accuracy"] <= 1.0
    # ours' wrong samples by kind add up to its error rate on the driving cases, per gain
    for gain, wrong in data["quality"]["ours_wrong_by_kind"].items():
        accuracy = data["quality"]["ours_online_driving"][gain]["accuracy"]
        assert sum(wrong.values()) == pytest.approx(1.0 - accuracy)
    names = {t["name"] for t in data["targets"]}
    assert {"throughput.samples_per_s", "throughput.speedup_vs_loop"} <= names
    out_text = capsys.readouterr().out
    assert "Targets" in out_text
    assert "Where ours/onl errs" in out_text
    # an existing JSON is not overwritten without --force, before any work is done
    assert main(["bench", "--quick", "--json", str(out), "--only", "quality"]) == 2


@pytest.mark.slow
@pytest.mark.usefixtures("tiny")
def test_quick_generalization_section_scores_each_run_at_its_own_gain() -> None:
    report = run_bench(quick=True, sections=["generalization"]).to_dict()
    section = report["generalization"]
    assert section["status"] == "measured"
    assert section["suite"] == "generalization"
    assert section["current_gains"] == ["own"]
    (spec,) = section["specs"]
    assert spec["current_gain"] in (0.3, 3.0)
    for metrics in section["detectors"].values():
        assert set(metrics["by_gain"]) == {"own"}
        assert 0.0 <= metrics["accuracy"] <= 1.0
        assert set(metrics["per_case"]) == {spec["name"]}
    prob = section["ours_probability"]["own"]
    assert 0.0 <= prob["brier"] <= 1.0
    assert prob["brier_decision"] is not None
    assert sum(b["n_samples"] for b in prob["reliability"]) == prob["n_samples"]
    assert report["targets"] == []  # reported, not a target


@pytest.mark.slow
@pytest.mark.usefixtures("tiny")
def test_quick_scaling_onboard_simulator_sections() -> None:
    report = run_bench(quick=True, sections=["scaling", "onboard", "simulator"]).to_dict()
    rows = report["scaling"]["rows"]
    assert [r["n_time_steps"] for r in rows] == [3000, 6000]
    for row in rows:
        assert row["elapsed_s"] > 0
        assert row["peak_rss_growth_bytes"] >= 0
        assert 0.0 <= row["contact_fraction"] <= 1.0
    assert report["onboard"]["tick"]["n_ticks"] > 0
    for tick in report["onboard"]["per_detector"].values():
        # the pass with the least median of PASSES passes, every pass's median beside it
        assert len(tick["pass_medians_us"]) == PASSES
        assert tick["median_us"] == min(tick["pass_medians_us"])
    assert report["onboard"]["dds_latency"] == "not measured: no onboard node yet"
    assert report["simulator"]["real_time_factor"] > 0
    statuses = {t["name"]: t["status"] for t in report["targets"]}
    assert set(statuses) == {
        "scaling.time_exponent",
        "scaling.memory_ratio_max",
        "onboard.tick_median_us",
        "onboard.tick_p99_us",
        "simulator.real_time_factor",
    }
    assert all(s in {"pass", "FAIL"} for s in statuses.values())


def test_only_help_names_every_section(capsys: pytest.CaptureFixture[str]) -> None:
    # the help is a literal (building the parser must not import the benchmarks); it must not
    # fall behind the sections there are
    with pytest.raises(SystemExit):
        main(["bench", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in SECTIONS:
        assert name in text, name
