"""``rimless detect`` and ``rimless calibrate`` end to end on a synthetic recording."""

from __future__ import annotations

from pathlib import Path

import h5py
import pytest

from rimless.cli.main import main
from rimless.detect.synthetic import synthetic_recording
from rimless.io import write_recording


@pytest.fixture(scope="module")
def rec_path(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "rec.h5"
    write_recording(path, synthetic_recording(gait="tripod", duration_s=3.0, seed=2))
    return path


@pytest.mark.parametrize("method", ["ours", "static", "calculated"])
def test_detect_writes_canonical_layout(
    rec_path: Path, tmp_path: Path, method: str, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "contacts.h5"
    assert main(["detect", str(rec_path), "--method", method, "-o", str(out)]) == 0
    with h5py.File(out, "r") as f:
        assert f["/time"].shape == (300,)
        assert set(f["/contact"]) == {f"{i:02d}" for i in range(1, 7)}
        assert "/contact_probability/01" in f
        p = f["/contact_probability/01"][:]
        assert ((p >= 0.0) & (p <= 1.0)).all()
        # ours writes a probability; the thesis detectors their 0/1 decision as a float
        assert ((p > 0.0) & (p < 1.0)).any() == (method == "ours")
    printed = capsys.readouterr().out
    assert "all" in printed
    assert "F1" in printed
    # refuses to overwrite without --force
    assert main(["detect", str(rec_path), "--method", method, "-o", str(out)]) == 2
    assert main(["detect", str(rec_path), "--online", "-o", str(out), "--force"]) == 0


def test_calibrate_then_detect(rec_path: Path, tmp_path: Path) -> None:
    cal = tmp_path / "cal.toml"
    assert main(["calibrate", str(rec_path), "-o", str(cal)]) == 0
    assert "gain" in cal.read_text()
    out = tmp_path / "c.csv"
    assert main(["detect", str(rec_path), "--calibration", str(cal), "-o", str(out)]) == 0
    assert out.read_text().splitlines()[0].startswith("time")


def test_bad_calibration_is_one_line_error(
    rec_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("not toml [")
    code = main(["detect", str(rec_path), "--calibration", str(bad), "-o", str(tmp_path / "x.h5")])
    assert code == 2
    assert "bad.toml" in capsys.readouterr().err


def test_an_output_of_unknown_format_fails_before_reading_the_recording(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # the recording does not exist: the output's error comes first, so no detection ran
    code = main(["detect", str(tmp_path / "missing.h5"), "-o", str(tmp_path / "out.txt")])
    assert code == 2
    err = capsys.readouterr().err
    assert "out.txt" in err
    assert "missing.h5" not in err
    assert "--format" not in err  # detect has no such option
    assert not (tmp_path / "out.txt").exists()


def test_detect_warns_of_a_long_gap_in_the_time_stamps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A recording whose stamps jump (a logger paused) is detected as it is, with a warning on
    stderr that says where and how to split it; a regular one gets none."""
    import dataclasses

    rec = synthetic_recording(gait="tripod", duration_s=3.0, seed=2)
    time_s = rec.time_s.copy()
    time_s[150:] += 0.4
    path = tmp_path / "gap.h5"
    write_recording(path, dataclasses.replace(rec, time_s=time_s))
    assert main(["detect", str(path), "-o", str(tmp_path / "out.h5")]) == 0
    err = capsys.readouterr().err
    assert f"{path}: warning: 1 time step(s) longer than 0.1 s" in err
    assert "rimless convert --regularize" in err
    regular = tmp_path / "regular.h5"
    write_recording(regular, rec)
    assert main(["detect", str(regular), "-o", str(tmp_path / "out2.h5")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_detect_prints_which_layer_of_ours_published(
    rec_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """For ours, each wheel's line says what share of its decisions the warm-up (a prior), the
    gait-phase map and the state machine published; the thesis detectors have no such columns."""
    assert main(["detect", str(rec_path), "--online", "-o", str(tmp_path / "a.h5")]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].split()[:5] == ["wheel", "contact", "warm-up", "map", "machine"]
    for line in lines[2:8]:
        warm, by_map, machine = (float(v) for v in line.split()[2:5])
        assert warm > 0.0  # every wheel starts with its warm-up
        assert warm + by_map + machine == pytest.approx(1.0, abs=2e-3)
    assert main(["detect", str(rec_path), "--method", "static", "-o", str(tmp_path / "b.h5")]) == 0
    assert "warm-up" not in capsys.readouterr().out
