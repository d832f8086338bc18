"""``rimless inspect`` and ``rimless convert`` end to end through rimless.cli.main.main."""

from __future__ import annotations

import tomllib
from pathlib import Path

import h5py
import numpy as np
import pytest

from rimless.cli.main import main
from rimless.io import read_recording, write_recording
from rimless.recording import MotorTrace, Recording


def _recording(n: int = 30) -> Recording:
    t = np.arange(n) / 100.0
    motors = {
        m: MotorTrace(current_a=np.sin(t) + i, position_rad=t * i, velocity_rad_s=np.full(n, i))
        for i, m in enumerate(("01", "02"), start=1)
    }
    return Recording(time_s=t, sample_rate_hz=100.0, motors=motors, attrs={"case": "cli"})


def _foreign(path: Path, n: int = 25) -> None:
    dtype = np.dtype([("time_ms", "f8"), ("cur_1", "f4"), ("pos_1", "f8"), ("vel_1", "f8")])
    table = np.zeros(n, dtype=dtype)
    table["time_ms"] = 10.0 * np.arange(n)
    table["cur_1"] = 250.0
    table["pos_1"] = np.arange(n) / 10.0
    table["vel_1"] = 10.0
    with h5py.File(path, "w") as f:
        f.create_dataset("data/table", data=table)
        f["data"].attrs["robot"] = "scout"


def test_inspect_prints_tree_and_proposes(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _foreign(tmp_path / "f.h5")
    out_map = tmp_path / "m.toml"
    assert main(["inspect", str(tmp_path / "f.h5"), "--propose-mapping", str(out_map)]) == 0
    text = capsys.readouterr().out
    assert "table  (25,)" in text
    assert "cur_1" in text
    assert "@robot = 'scout'" in text
    assert "proposed mapping" in text
    proposal = tomllib.loads(out_map.read_text())
    assert proposal["time"] == {"dataset": "/data/table", "field": "time_ms", "unit": "ms"}
    assert proposal["motors"]["01"]["current"]["field"] == "cur_1"
    # the mapping exists now: refuse, then --force
    assert main(["inspect", str(tmp_path / "f.h5"), "--propose-mapping", str(out_map)]) == 2
    assert "exists" in capsys.readouterr().err
    assert (
        main(["inspect", str(tmp_path / "f.h5"), "--propose-mapping", str(out_map), "--force"]) == 0
    )


def test_convert_foreign_with_proposed_mapping(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    _foreign(tmp_path / "f.h5")
    out_map = tmp_path / "m.toml"
    assert main(["inspect", str(tmp_path / "f.h5"), "--propose-mapping", str(out_map)]) == 0
    text = out_map.read_text().replace('unit = "A"', 'unit = "mA"')
    out_map.write_text(text)
    out = tmp_path / "c.h5"
    assert main(["convert", str(tmp_path / "f.h5"), "--mapping", str(out_map), "-o", str(out)]) == 0
    rec = read_recording(out)
    np.testing.assert_allclose(rec.motors["01"].current_a, 0.25)
    np.testing.assert_allclose(rec.time_s, np.arange(25) / 100.0, atol=1e-12)
    assert rec.sample_rate_hz == pytest.approx(100.0)


@pytest.mark.parametrize(
    ("name", "extra"),
    [("o.csv", []), ("o.mcap", []), ("o.db3", []), ("bag", ["--format", "rosbag2"])],
)
def test_convert_between_formats(tmp_path: Path, name: str, extra: list[str]) -> None:
    rec = _recording()
    write_recording(tmp_path / "in.h5", rec)
    out = tmp_path / name
    assert main(["convert", str(tmp_path / "in.h5"), "-o", str(out), *extra]) == 0
    back_path = tmp_path / "back.h5"
    assert main(["convert", str(out), "-o", str(back_path)]) == 0
    back = read_recording(back_path)
    np.testing.assert_array_equal(back.motors["02"].current_a, rec.motors["02"].current_a)
    assert main(["inspect", str(out)]) == 0


def test_convert_errors_exit_2_without_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    write_recording(tmp_path / "in.h5", _recording())
    (tmp_path / "out.csv").write_text("keep")
    assert main(["convert", str(tmp_path / "in.h5"), "-o", str(tmp_path / "out.csv")]) == 2
    err = capsys.readouterr().err
    assert "exists" in err
    assert "Traceback" not in err
    assert (tmp_path / "out.csv").read_text() == "keep"
    assert (
        main(["convert", str(tmp_path / "in.h5"), "-o", str(tmp_path / "out.csv"), "--force"]) == 0
    )
    assert main(["convert", str(tmp_path / "nope.h5"), "-o", str(tmp_path / "x.h5")]) == 2
    assert "does not exist" in capsys.readouterr().err
    _foreign(tmp_path / "f.h5")
    assert main(["convert", str(tmp_path / "f.h5"), "-o", str(tmp_path / "y.h5")]) == 2
    assert "propose-mapping" in capsys.readouterr().err
    assert main(["convert", str(tmp_path / "in.h5"), "-o", str(tmp_path / "z.xyz")]) == 2
    assert "--format" in capsys.readouterr().err  # convert has one
    assert main(["inspect", str(tmp_path / "nope.h5")]) == 2
    assert not (tmp_path / "x.h5").exists()
    assert not (tmp_path / "y.h5").exists()


def test_convert_regularize_splits_segments(tmp_path: Path) -> None:
    rec = _recording(40)
    t = np.r_[rec.time_s[:20], rec.time_s[20:] + 1.0]
    gapped = Recording(time_s=t, sample_rate_hz=100.0, motors=rec.motors)
    write_recording(tmp_path / "in.csv", gapped)
    out = tmp_path / "out.h5"
    assert main(["convert", str(tmp_path / "in.csv"), "-o", str(out), "--regularize"]) == 0
    assert [len(read_recording(tmp_path / f"out-00{i}.h5")) for i in (1, 2)] == [20, 20]
