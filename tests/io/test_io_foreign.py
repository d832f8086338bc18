"""A foreign layout (compound table, mA, motor-side encoder counts, rpm, ns) via a mapping."""

from __future__ import annotations

import math
from pathlib import Path

import h5py
import numpy as np
import pytest

from rimless.errors import RecordingError
from rimless.io import load_mapping, propose_mapping, read_recording, write_recording

MAPPING = """
sample_rate_hz = 100.0

[time]
dataset = "/log/samples"
field = "stamp_ns"
unit = "ns"

[defaults.current]
unit = "mA"

[defaults.position]
unit = "counts"
counts_per_rev = 2048
gear_ratio = 66.0
side = "motor"

[defaults.velocity]
unit = "rpm"
gear_ratio = 66.0
side = "motor"
"""
N = 30
COUNTS_PER_REV = 2048
GEAR = 66.0


def _write_foreign(path: Path) -> np.ndarray:
    dtype = np.dtype(
        [("stamp_ns", np.int64)]
        + [(f"cur{i}", np.float32) for i in (1, 2)]
        + [(f"enc{i}", np.int32) for i in (1, 2)]
        + [(f"rpm{i}", np.float64) for i in (1, 2)]
    )
    table = np.zeros(N, dtype=dtype)
    table["stamp_ns"] = 1_700_000_000_000_000_000 + np.arange(N) * 10_000_000
    for i in (1, 2):
        table[f"cur{i}"] = 150.0 * i + np.arange(N)  # mA
        table[f"enc{i}"] = 1000 * i + 37 * np.arange(N)  # motor-side counts
        table[f"rpm{i}"] = 1200.0 * i  # motor rpm
    with h5py.File(path, "w") as f:
        f.create_dataset("/log/samples", data=table)
        f.create_dataset("/log/temperature", data=np.zeros(N))
    return table


def _mapping_text() -> str:
    motors = ""
    for i in (1, 2):
        m = f"0{i}"
        for kind, fld in (("current", "cur"), ("position", "enc"), ("velocity", "rpm")):
            motors += f'\n[motors."{m}".{kind}]\ndataset = "/log/samples"\nfield = "{fld}{i}"\n'
    return MAPPING + motors


def test_foreign_layout_converts_to_expected_values(tmp_path: Path) -> None:
    table = _write_foreign(tmp_path / "foreign.h5")
    (tmp_path / "map.toml").write_text(_mapping_text())
    rec = read_recording(tmp_path / "foreign.h5", mapping=tmp_path / "map.toml")
    np.testing.assert_allclose(rec.time_s, np.arange(N) * 0.01, rtol=0, atol=1e-12)
    for i in (1, 2):
        tr = rec.motors[f"0{i}"]
        np.testing.assert_allclose(tr.current_a, (150.0 * i + np.arange(N)) / 1000.0)
        expected_rad = (1000 * i + 37 * np.arange(N)) / COUNTS_PER_REV * 2 * math.pi / GEAR
        np.testing.assert_allclose(tr.position_rad, expected_rad, rtol=1e-12)
        np.testing.assert_allclose(tr.velocity_rad_s, 1200.0 * i * 2 * math.pi / 60 / GEAR)
    assert table["cur1"][0] == pytest.approx(150.0)
    # and on to canonical, where it reads without a mapping
    write_recording(tmp_path / "canonical.h5", rec)
    again = read_recording(tmp_path / "canonical.h5")
    np.testing.assert_array_equal(again.motors["02"].position_rad, rec.motors["02"].position_rad)


def test_column_of_2d_dataset_and_index_time(tmp_path: Path) -> None:
    with h5py.File(tmp_path / "f.h5", "w") as f:
        f["idx"] = np.arange(10, 20)
        f["cur"] = np.arange(20.0).reshape(10, 2)
        f["pos"] = np.ones((10, 2))
        f["vel"] = np.full((10, 2), 2.0)
    text = '[time]\ndataset = "/idx"\nunit = "index"\nrate_hz = 50.0\n'
    for k in ("current", "position", "velocity"):
        text += f'[motors."05".{k}]\ndataset = "/{k[:3]}"\ncolumn = 1\n'
    (tmp_path / "m.toml").write_text(text)
    rec = read_recording(tmp_path / "f.h5", mapping=tmp_path / "m.toml")
    np.testing.assert_allclose(rec.time_s, np.arange(10) / 50.0)
    np.testing.assert_array_equal(rec.motors["05"].current_a, np.arange(1.0, 20.0, 2.0))
    assert rec.sample_rate_hz == pytest.approx(50.0)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (("/log/samples", "/log/nothing"), "no such dataset"),
        (('field = "cur1"', 'field = "cur9"'), "no field 'cur9'"),
        (('field = "cur1"', "column = 0"), "a column needs a 2-D dataset"),
        (('unit = "mA"', 'unit = "kA"'), "unknown unit 'kA'"),
        (("counts_per_rev = 2048", "counts_per_rev = 0"), "counts_per_rev"),
    ],
)
def test_mapping_that_points_nowhere(tmp_path: Path, edit: tuple[str, str], message: str) -> None:
    _write_foreign(tmp_path / "foreign.h5")
    text = _mapping_text()
    old, new = edit
    assert old in text
    (tmp_path / "map.toml").write_text(text.replace(old, new, 1))
    with pytest.raises(RecordingError, match=message) as info:
        read_recording(tmp_path / "foreign.h5", mapping=load_mapping(tmp_path / "map.toml"))
    assert "map.toml" in str(info.value) or "foreign.h5" in str(info.value)


def test_foreign_without_mapping_says_what_to_do(tmp_path: Path) -> None:
    _write_foreign(tmp_path / "foreign.h5")
    with pytest.raises(RecordingError, match="propose-mapping"):
        read_recording(tmp_path / "foreign.h5")


def test_proposed_mapping_finds_the_signals(tmp_path: Path) -> None:
    _write_foreign(tmp_path / "foreign.h5")
    proposal, notes = propose_mapping(tmp_path / "foreign.h5")
    assert proposal["time"] == {"dataset": "/log/samples", "field": "stamp_ns", "unit": "ns"}
    motors = proposal["motors"]
    assert sorted(motors) == ["01", "02"]
    assert motors["01"]["current"] == {"dataset": "/log/samples", "field": "cur1", "unit": "A"}
    assert motors["02"]["position"]["unit"] == "counts"
    assert motors["02"]["velocity"]["unit"] == "rpm"
    assert any("counts_per_rev" in n for n in notes)
